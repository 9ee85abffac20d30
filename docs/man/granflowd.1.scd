granflowd(1)

# NAME

granflowd - event-driven simulation of a sheared granular fluid, as a
checkpointable daemon

# SYNOPSIS

*granflowd* [_OPTIONS_] [_SCENE.yaml_]

*granflowd* --check [_SCENE.yaml_] [--set _KEY=VALUE_]...

*granflowd* --resume _FILE_|*latest* [_SCENE.yaml_] [--set _KEY=VALUE_]...

*granflowd* --from _SNAPSHOT_ [_SCENE.yaml_] [--set _KEY=VALUE_]...

# DESCRIPTION

*granflowd* simulates smooth inelastic hard disks in uniform shear flow under
Lees-Edwards boundaries, event by event, as in M. Alam and S. Luding, Phys.
Fluids 15, 2298 (2003). It runs one scene (*granflow-scene*(5)) in the
foreground; without _SCENE.yaml_ it runs the built-in default, the paper's
Fig. 1 state (N = 1024, area fraction 0.5, restitution 0.7, 1000 + 15000
collisions per disk).

While it runs it serves a control socket that *granflowctl*(1) talks to, and
writes snapshots from which a run continues bit for bit. At the end it writes
_STATE\_DIR_/results.h5 (HDF5, H5MD 1.1) and prints every average with its
standard error on standard output. The same scene and seed give bitwise the
same run.

# OPTIONS

*--set* _KEY=VALUE_
	Override one scene key: a dotted path, _VALUE_ read as YAML, e.g.
	*--set particles.count=4096*, *--set observables=[stress]*,
	*--set run.target\_error={N1: 0.005}*. Repeatable; applied in order after
	the scene file.

*--state-dir* _DIR_
	Where results.h5 and snapshots/ go. Default: *$STATE\_DIRECTORY* under
	systemd, else ./granflow-state. A missing directory is created (with its
	parents, mode 0755 before the umask).

*--socket* _PATH_
	The control socket, mode 0600. Default: *$RUNTIME\_DIRECTORY*/control.sock
	under systemd, else _STATE\_DIR_/control.sock.

*--group-access*
	Make the socket mode 0660 and answer clients of granflowd's group (by
	their gid or a supplementary group) as well as its own user and root.
	The unit granflowd@.service passes it, for the group granflow.

*--resume* _FILE_|*latest*
	Continue a run from a snapshot. *latest* takes the newest
	_STATE\_DIR_/snapshots/snap-\*.h5 that loads (damaged newer ones are
	skipped and logged), starts a fresh run when there is none, and exits 2
	when every one is damaged. The scene comes from the snapshot; a scene
	file and *--set* given as well apply on top of it (extending the run)
	and may change only the run-length keys *run.measure*,
	*run.target\_error*, *run.until\_time*, *run.stop\_after\_crystal* and
	*snapshots.\**; a done run whose end they move goes on measuring. Any
	other key that differs: exit 2, naming the key (and the scene file's
	line).

*--from* _SNAPSHOT_
	Branch: start a new run (a new run id, collisions from 0) in a state
	directory that holds no run yet, from the snapshot's disks (positions and
	velocities bit for bit) and its scene, with the scene file and *--set*
	on top: restitution, TC time, shear rate (not switched on or off), seed,
	observables, sampling and run lengths may differ; *particles.count* and
	*particles.area\_fraction* may not (exit 2 naming the key). The first
	snapshot, snap-000000000000000.h5, is the start; results.h5 and every
	snapshot record the parent (parent\_file, parent\_run\_id,
	parent\_collisions).

*--log-every* _SECONDS_
	Without the progress line (standard error not a terminal, or
	*--no-progress*), log a status line every _SECONDS_ (default 60; 0 =
	none): collisions, rate, phase, simulated time, T, N1 ± error, ETA.
	granflowd also logs a start line (pid, version, scene, N, area fraction,
	restitution, socket, state directory, run id, resumed or branched from),
	one line per snapshot and an end line.

*--check*
	Validate the scene, print it fully resolved with one comment per key,
	and exit.

*--progress*, *--no-progress*
	Force the progress line on standard error on or off (default: on when
	standard error is a terminal).

*-h*, *--help*
	Usage.

*--version*
	Program version.

# SNAPSHOTS AND SIGNALS

Snapshots (_STATE\_DIR_/snapshots/snap-_COLLISIONS_.h5, the newest
*snapshots.keep* kept) are written every *snapshots.every\_collisions*
collisions, every *snapshots.every\_seconds* wall seconds (0: off), on
*granflowctl checkpoint*, on *SIGUSR1* (the run goes on), at the end of the
run, and on *granflowctl stop* or the first *SIGTERM*/*SIGINT*, after which
results.h5 is written and granflowd exits 0. A second *SIGTERM*/*SIGINT* exits
at once. A failed periodic snapshot is reported and retried; a failed final
snapshot makes the exit status 3. The file layouts are in docs/files.md and
docs/state-format.md of the source tree; locking and signals in
docs/reliability.md.

# EXIT STATUS

*0*
	Finished, or stopped after a final snapshot.

*2*
	Bad input: a scene key, type or range (one sentence naming the file,
	line, key and the allowed range), a bad option, a snapshot that does not
	load, a scene that differs from the snapshot's.

*3*
	I/O failure (state directory, snapshot, results.h5).

*4*
	Numerical failure: an overlap, a non-finite value, or an inelastic
	collapse the TC model did not stop. The last good snapshot is kept.

# ENVIRONMENT

*STATE\_DIRECTORY*, *RUNTIME\_DIRECTORY*
	Set by systemd (StateDirectory=, RuntimeDirectory=): the defaults of
	*--state-dir* and *--socket*.

*NOTIFY\_SOCKET*, *WATCHDOG\_USEC*
	Under systemd (Type=notify) granflowd sends READY=1, STATUS= lines,
	WATCHDOG=1 and STOPPING=1.

# EXAMPLES

```
granflowd --state-dir run1 /etc/granflow/scenes/usf-nu0.50-e0.70.yaml &
granflowctl --state-dir run1 status --human
granflowctl --state-dir run1 stop
granflowd --state-dir run1 --resume latest
granflowctl summary run1/results.h5
```

# SEE ALSO

*granflowctl*(1), *granflow-scene*(5), *granflow-sweep*(1),
*granflow-plot*(1), *systemctl*(1); the unit granflowd@.service and
docs/service.md.
