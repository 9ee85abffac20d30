/* options.c - granflowd's command line: --help, the options, one-line errors. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "daemon.h"

static void usage(FILE *f)
{
	fprintf(f,
"Usage: granflowd [OPTIONS] [SCENE.yaml]\n"
"       granflowd --resume FILE|latest [SCENE.yaml] [--set KEY=VALUE ...]\n"
"       granflowd --from SNAPSHOT [SCENE.yaml] [--set KEY=VALUE ...]\n"
"\n"
"Event-driven simulation of smooth inelastic hard disks in uniform shear flow\n"
"(Lees-Edwards boundaries), after Alam & Luding, Phys. Fluids 15, 2298 (2003).\n"
"Runs one scene in the foreground; without SCENE.yaml it runs the built-in\n"
"default scene (the paper's Fig. 1: N=1024, nu=0.5, e=0.7, 1000 + 15000\n"
"collisions per disk).  At the end it writes STATE_DIR/results.h5 and prints\n"
"every average with its standard error.  While it runs, granflowctl talks to\n"
"it over the control socket (status, get, series, observables, checkpoint,\n"
"stop, help).\n"
"\n"
"Options:\n"
"  --set KEY=VALUE   override one scene key (dotted path, VALUE read as YAML,\n"
"                    e.g. --set particles.count=4096 --set observables=[stress]);\n"
"                    repeatable, applied in order after the scene file\n"
"  --state-dir DIR   where results and snapshots go\n"
"                    (default $STATE_DIRECTORY under systemd, else ./granflow-state)\n"
"  --socket PATH     control socket, mode 0600 (default $RUNTIME_DIRECTORY/control.sock\n"
"                    under systemd, else STATE_DIR/control.sock)\n"
"  --group-access    socket mode 0660, files 0640, directories 0750: members of\n"
"                    granflowd's group may use the socket and read the results\n"
"  --resume FILE|latest  continue a run from a snapshot; `latest` takes the newest\n"
"                    STATE_DIR/snapshots/snap-*.h5 of this run that loads (damaged,\n"
"                    foreign or renamed ones are skipped and logged) and starts a\n"
"                    fresh run if there is none (exit 2 if every one is damaged).\n"
"                    The scene comes from the snapshot; a SCENE.yaml and --set given\n"
"                    as well apply on top of it and may change only the run-length\n"
"                    keys (run.measure, run.target_error, run.until_time,\n"
"                    run.stop_after_crystal, snapshots.*): extending a run; a done\n"
"                    run with a larger run.measure goes on measuring.  Any other\n"
"                    key that differs: exit 2, naming it (and its line)\n"
"  --from SNAPSHOT   branch: a new run (new run id, collisions from 0, in its own\n"
"                    state directory) from the snapshot's disks, with the snapshot's\n"
"                    scene under SCENE.yaml and --set: restitution, tc_time, shear\n"
"                    rate, seed, observables, sampling and run lengths may differ,\n"
"                    particles.count and particles.area_fraction may not\n"
"  --check           validate the scene, print it fully resolved, exit\n"
"  --progress / --no-progress  force the progress line on or off\n"
"                    (default: on when stderr is a terminal)\n"
"  --log-every SEC   a status line in the log every SEC seconds (default 60;\n"
"                    0 = none): collisions, rate, phase, T, N1 +- error, ETA\n"
"  -h, --help        this text\n"
"  --version         program version\n"
"\n"
"Snapshots (STATE_DIR/snapshots/snap-<collisions>.h5, the newest snapshots.keep\n"
"kept) are written every snapshots.every_seconds wall seconds (default 600) and\n"
"every snapshots.every_collisions collisions (default 0 = off), on `granflowctl\n"
"checkpoint`, on SIGUSR1 (the run goes on), at the end of the run, and on\n"
"`granflowctl stop` or the first SIGTERM, SIGINT, SIGHUP, SIGQUIT (or SIGALRM,\n"
"SIGXCPU, SIGPWR, real-time signals): then results.h5 is written and granflowd\n"
"exits 0.  Each snapshot is logged with its size, write time and RSS.  SIGUSR2\n"
"logs a status line.  A second stopping signal exits at once: status 0 if the\n"
"final snapshot was already written, else 3.  A failed periodic snapshot is\n"
"reported and retried at the next interval, the older snapshots stay; a failed\n"
"final snapshot on stop/signal/end of run makes the exit status 3.  A\n"
"numerically failed state is never snapshotted.\n"
"\n"
"One granflowd per state directory: it holds an flock on STATE_DIR/lock (with\n"
"its pid) while it runs; a second one exits 2 naming the holder's pid.  Every\n"
"run has a run id (STATE_DIR/run-id, /granflow@run_id in snapshots,\n"
"/parameters@run_id in results.h5); --resume latest takes only snapshots of this\n"
"run whose content matches their name and skips (and logs) anything else,\n"
"non-regular files included.  Files are created 0600, directories 0700.\n"
"\n"
"Exit status: 0 finished (or stopped after a final snapshot), 2 bad input,\n"
"3 I/O failure, 4 numerical failure (overlap, non-finite value, or inelastic\n"
"collapse the TC model did not stop; the last good snapshot is kept).\n");
}


static int bad(const char *what, const char *arg)
{
	fprintf(stderr, "granflowd: %s '%s'; see 'granflowd --help'\n", what, arg);
	return EXIT_BADINPUT;
}

int options_parse(int argc, char **argv, struct options *o)
{
	enum { OPT_SET = 256, OPT_STATE, OPT_SOCKET, OPT_RESUME, OPT_FROM, OPT_CHECK, OPT_PROGRESS,
	       OPT_NOPROGRESS, OPT_VERSION, OPT_GROUP, OPT_LOG_EVERY };
	static const struct option opts[] = {
		{ "set", required_argument, NULL, OPT_SET },
		{ "state-dir", required_argument, NULL, OPT_STATE },
		{ "socket", required_argument, NULL, OPT_SOCKET },
		{ "resume", required_argument, NULL, OPT_RESUME },
		{ "from", required_argument, NULL, OPT_FROM },
		{ "check", no_argument, NULL, OPT_CHECK },
		{ "progress", no_argument, NULL, OPT_PROGRESS },
		{ "no-progress", no_argument, NULL, OPT_NOPROGRESS },
		{ "log-every", required_argument, NULL, OPT_LOG_EVERY },
		{ "help", no_argument, NULL, 'h' },
		{ "version", no_argument, NULL, OPT_VERSION },
		{ "group-access", no_argument, NULL, OPT_GROUP },
		{ NULL, 0, NULL, 0 },
	};
	int c;
	char *end;
	memset(o, 0, sizeof(*o));
	o->state_dir = getenv("STATE_DIRECTORY");
	o->show_progress = isatty(2);
	o->log_every = 60;
	o->sets = calloc((size_t)argc + 1, sizeof(*o->sets));
	if (!o->sets)
		return EXIT_IO;
	opterr = 0; /* a wrong option: one line of our own (below) */
	while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
		switch (c) {
		case OPT_GROUP: control_set_group_access(1); break;
		case OPT_SET: o->sets[o->nsets++] = optarg; break;
		case OPT_STATE: o->state_dir = optarg; break;
		case OPT_SOCKET: o->socket_path = optarg; break;
		case OPT_RESUME: o->resume = optarg; break;
		case OPT_FROM: o->from = optarg; break;
		case OPT_CHECK: o->check = 1; break;
		case OPT_PROGRESS: o->show_progress = 1; break;
		case OPT_NOPROGRESS: o->show_progress = 0; break;
		case OPT_LOG_EVERY:
			o->log_every = strtod(optarg, &end);
			if (end == optarg || *end || !isfinite(o->log_every) || o->log_every < 0)
				return bad("--log-every takes seconds >= 0, not", optarg);
			break;
		case 'h': usage(stdout); return 0;
		case OPT_VERSION: printf("granflowd %s\n", GF_VERSION_STRING); return 0;
		default:
			if (optopt && c == '?')
				fprintf(stderr, "granflowd: unknown option '-%c'; see 'granflowd --help'\n", optopt);
			else
				return bad(c == ':' ? "missing the argument of option" : "unknown option",
					   argv[optind - 1]);
			return EXIT_BADINPUT;
		}
	}
	if (optind < argc - 1) {
		fprintf(stderr, "granflowd: only one scene file may be given (got '%s' and '%s')\n",
			argv[optind], argv[optind + 1]);
		return EXIT_BADINPUT;
	}
	if (o->resume && o->from) {
		fprintf(stderr, "granflowd: --resume and --from exclude each other: --resume continues "
			"this state directory's run, --from starts a new one; see 'granflowd --help'\n");
		return EXIT_BADINPUT;
	}
	o->scene_file = optind < argc ? argv[optind] : NULL;
	if (!o->state_dir || !*o->state_dir)
		o->state_dir = "./granflow-state";
	return -1;
}
