granflowctl(1)

# NAME

granflowctl - query and control a running granflowd, summarise a results file

# SYNOPSIS

*granflowctl* [_OPTIONS_] _COMMAND_ [_ARGS_] [_OPTIONS_]

*granflowctl* summary [_RESULTS.h5_]

# DESCRIPTION

*granflowctl* sends one request to a running *granflowd*(1) over its control
socket and prints the reply: one JSON object on one line, or with *--human* a
readable form. Options may come before or after the command; *--* ends them.
The protocol (every command and reply field) is in docs/protocol.md of the
source tree.

# COMMANDS

*status*
	Scene, phase (equilibrating, measuring, done, failed), collisions,
	simulated time, collisions per second, ETA, last snapshot, digest, pid.

*get* *T*|*gamma\_cal*
	The latest sampled value, its time and collision count.

*series* *T*|*gamma\_cal* [*since=*_TIME_] [*limit=*_N_]
	Sampled points with time > _TIME_, the last _N_ of them (default 1000,
	at most 100000).

*observables*
	Every average the scene measures, so far, with its unit, standard error,
	blocks, effective samples, drift z; the box's slow shear mode; phase,
	stationarity and the verdict. With *--human*: the table of *summary*.

*crystal*
	The latest crystal status (fluid, ordering, crystal).

*checkpoint*
	Write a snapshot now; prints its path.

*stop*
	Final snapshot and results.h5, then granflowd exits 0.

*help*
	The daemon's own list of commands.

*summary* [_RESULTS.h5_]
	Read a results file (no daemon needed) and print its table of averages:
	mean ± error (the error to two significant digits, the mean to the same
	decimal place), unit, blocks, effective samples where the file has them,
	the drift z between the halves of the measurement, then phase,
	stationarity and verdict. An error that is NaN prints as *too short*;
	one the file flags as not to be trusted (stderr\_status) prints the
	reason instead (*too short*, *too few blocks*, ...). Then the box's
	slow shear mode (its decay time, *too short* when not trusted).
	Without a file: the same table from the running daemon (its
	*observables* reply) named by *--socket*, *--state-dir* or
	*--instance*; when no daemon listens there, results.h5 of that run
	(else ./granflow-state/results.h5). granflowd prints the same table at
	the end of a run.

# OPTIONS

*--socket* _PATH_
	The control socket. Default: *$RUNTIME\_DIRECTORY*/control.sock, else
	./granflow-state/control.sock.

*--state-dir* _DIR_
	The daemon's state directory: _DIR_/control.sock.

*--instance* _NAME_
	The systemd instance granflowd@_NAME_: /run/granflow/_NAME_/control.sock,
	results in /var/lib/granflow/_NAME_. Only one of *--socket*,
	*--state-dir* and *--instance* may be given.

*--human*
	Readable output: status as key: value lines, observables as the table of
	*summary* (mean ± error with matching digits, unit, drift z), series as
	two columns; errors on standard error.

*--timeout* _SEC_
	Wait at most _SEC_ seconds for the reply (default 30).

*-h*, *--help*
	Usage.

*--version*
	Program and protocol version.

# EXIT STATUS

*0*
	Success.

*1*
	The daemon answered with an error; for *summary*, the file is missing,
	not HDF5 or not a results file (a snapshot, say).

*2*
	Usage error: one line, ending in "see 'granflowctl --help'".

*3*
	No granflowd reachable: none listening on the socket ("no granflowd
	listening on PATH (no such file)" or "(connection refused)"), permission
	denied (the socket or its directory is not open to this user: join the
	group granflow for a service instance), or no reply within *--timeout*.

# EXAMPLES

```
granflowctl --state-dir run1 status --human
granflowctl --instance usf-nu0.50-e0.70 observables --human
granflowctl --state-dir run1 series T since=100 limit=5 --human
granflowctl summary run1/results.h5
```

# SEE ALSO

*granflowd*(1), *granflow-scene*(5)
