/* protocol.h - the granflowd control protocol, shared by daemon and client.
 *
 * Transport: a Unix stream socket, owner-only (0600).  The client sends one
 * request per line: UTF-8 text, at most GF_PROTO_MAX_REQUEST bytes counting
 * the terminating '\n', words separated by blanks, "key=value" for options.
 * The daemon answers every request with exactly one JSON object on one line
 * (compact, '\n'-terminated), in request order.  Any reply that carries
 * GF_PF_ERROR failed; the connection and the run go on after it, except for
 * an over-long request, after which the daemon closes the connection.
 *
 * Version history (GF_PROTOCOL_VERSION, reported by `status` and `help`):
 *   1  first version: status, get, series, observables, crystal,
 *      checkpoint, stop, help.  Added since, within the rule below:
 *      observables' unit, drift_z and slow_mode, help's units.
 *
 * Compatibility rule: a new version may add commands and reply fields; a
 * field's name, type and meaning never change without a new version.
 */
#ifndef GRANFLOW_PROTOCOL_H
#define GRANFLOW_PROTOCOL_H

#define GF_PROTOCOL_VERSION 1

/* Longest request line, '\n' included. */
#define GF_PROTO_MAX_REQUEST 4096
/* Default and largest number of points `series` returns. */
#define GF_PROTO_SERIES_LIMIT 1000
#define GF_PROTO_SERIES_LIMIT_MAX 100000
/* Socket file name inside the runtime or state directory. */
#define GF_PROTO_SOCKET_NAME "control.sock"

/* Commands (first word of a request). */
#define GF_CMD_STATUS      "status"       /* status */
#define GF_CMD_GET         "get"          /* get NAME [blocks] */
#define GF_CMD_SERIES      "series"       /* series NAME [since=TIME] [limit=N] [blocks] */
#define GF_CMD_OBSERVABLES "observables"  /* observables */
#define GF_CMD_CRYSTAL     "crystal"      /* crystal */
#define GF_CMD_CHECKPOINT  "checkpoint"   /* checkpoint */
#define GF_CMD_STOP        "stop"         /* stop */
#define GF_CMD_HELP        "help"         /* help */

/* Series names accepted by get and series (sampled; any other NAME is an
 * average, gf_avg_name, answered with its block values). */
#define GF_SERIES_NAME_T         "T"
#define GF_SERIES_NAME_GAMMA_CAL "gamma_cal"
/* Options of series. */
#define GF_OPT_SINCE "since"
#define GF_OPT_LIMIT "limit"

/* Reply fields.  Numbers are JSON numbers; a value that is not a finite
 * number (not yet measured, too few blocks) is null. */
#define GF_PF_ERROR       "error"         /* string: what was wrong; any command */
#define GF_PF_PROTOCOL    "protocol"      /* integer: GF_PROTOCOL_VERSION (status, help) */
/* status */
#define GF_PF_SCENE       "scene"         /* string: scene name */
#define GF_PF_PHASE       "phase"         /* string: equilibrating|measuring|done|failed */
#define GF_PF_COLLISIONS  "collisions"    /* integer: collisions so far (also get) */
#define GF_PF_TIME        "time"          /* number: simulated time, 1/gamma (also get) */
#define GF_PF_RATE        "collisions_per_second" /* number: recent wall-clock rate */
#define GF_PF_ETA         "eta_seconds"   /* number|null: null if open-ended or unknown */
#define GF_PF_LAST_SNAP   "last_snapshot" /* string|null: path of the newest snapshot */
#define GF_PF_DIGEST      "digest"        /* string "0x%016x": gf_run_digest of the state */
#define GF_PF_PID         "pid"           /* integer: daemon process id */
/* get, series */
#define GF_PF_NAME        "name"          /* string: series name */
#define GF_PF_VALUE       "value"         /* get: number; series: array of numbers */
#define GF_PF_T           "t"             /* series: array of times (ascending) */
#define GF_PF_KIND        "kind"          /* string: "samples" (T, gamma_cal) or "blocks" */
#define GF_PF_BLOCK_WIDTH "block_width"   /* integer: elementary blocks (N/2 collisions) per block value */
				       /* series of blocks: also "collisions", array of integers at each block's end */
/* observables */
#define GF_PF_OBSERVABLES "observables"   /* object: name -> {mean, stderr, unit, blocks, drift_z,
					   * stderr_reason, still_needed, n_eff, tau_time,
					   * tau_collisions}; then slow_mode */
#define GF_PF_MEAN        "mean"          /* number|null */
#define GF_PF_STDERR      "stderr"        /* number|null */
#define GF_PF_BLOCKS      "blocks"        /* integer: blocks behind the error */
#define GF_PF_STATIONARY  "stationary"    /* bool: no drift beyond GF_DRIFT_Z; null: too short to tell */
/* observables (per average) and status (per target), issue 9 (docs/errors.md) */
#define GF_PF_STDERR_REASON "stderr_reason" /* string: "ok", "too short", "too few blocks", "undefined", "not finite" */
#define GF_PF_N_EFF       "n_eff"         /* number|null: effective independent samples */
#define GF_PF_TAU_TIME    "tau_time"      /* number|null: integrated correlation time, 1/gamma */
#define GF_PF_TAU_COLL    "tau_collisions" /* number|null: the same in collisions per disk */
#define GF_PF_NEEDED      "still_needed"  /* object|null: {target, collisions, time, wall_seconds} */
#define GF_PF_TARGETS     "targets"       /* status: object: name -> {stderr, stderr_reason, target,
					   * collisions, time, wall_seconds} */
#define GF_PF_TARGET      "target"        /* number: run.target_error entry */
#define GF_PF_WALL_SECONDS "wall_seconds" /* number|null */
#define GF_PF_UNIT        "unit"          /* string: the unit of mean and stderr (observables) */
#define GF_PF_DRIFT_Z     "drift_z"       /* number|null: (second half - first half) / error */
#define GF_PF_SLOW_MODE   "slow_mode"     /* observables: {tau_time, tau_collisions, trusted} of the
					   * box's slow shear mode, or null where not measured */
#define GF_PF_TRUSTED     "trusted"       /* bool */
#define GF_PF_UNITS       "units"         /* help: object: field or average name -> unit */
#define GF_PF_VERDICT     "verdict"       /* string: sentence on stationarity/targets */
#define GF_PF_MEASURED_COLLISIONS "measured_collisions" /* integer */
#define GF_PF_MEASURED_TIME "measured_time" /* number */
/* crystal */
#define GF_PF_STATUS      "status"        /* string: fluid|ordering|crystal|not measured */
#define GF_PF_FRACTION    "fraction"      /* number: crystalline disks / N */
#define GF_PF_PSI6        "psi6"          /* number: global |<psi6>| */
#define GF_PF_BAND        "band"          /* {"centre", "width"} of the crystal band, or null */
#define GF_PF_CENTRE      "centre"        /* number: band centre y in [-1/2, 1/2) */
#define GF_PF_WIDTH       "width"         /* number: band width (box lengths) */
#define GF_PF_SINCE       "since"         /* number: time the current status began (sampled) */
#define GF_PF_ORIENTATION "orientation"   /* number: degrees in (-30, 30], band lattice bond vs flow x, or null */
#define GF_PF_BAND_AREA_FRACTION "band_area_fraction" /* number: area fraction inside the band, or null */
#define GF_PF_PLUG_VELOCITY "plug_velocity" /* number: band's mean vx / (gamma L), or null */
#define GF_PF_ONSET       "onset"         /* number: first crystal sample of the current crystal episode
                                           * (gaps <= GF_CRYSTAL_GAP), or null */
#define GF_PF_NOTE        "note"          /* string: explanation */
/* checkpoint, stop */
#define GF_PF_SNAPSHOT    "snapshot"      /* string: path of the snapshot written */
#define GF_PF_STOPPING    "stopping"      /* bool true: the daemon exits after this reply */
/* help */
#define GF_PF_COMMANDS    "commands"      /* array of {"name", "usage", "doc"} */
#define GF_PF_USAGE       "usage"         /* string */
#define GF_PF_DOC         "doc"           /* string */

#endif
