granflow-scene(5)

# NAME

granflow-scene - the scene file of granflowd: one simulation's parameters, YAML

# SYNOPSIS

_NAME_.yaml, e.g. /etc/granflow/scenes/_NAME_.yaml for granflowd@_NAME_

# DESCRIPTION

A scene is a YAML mapping (one document) of sections and keys. Every key has a
default, so an empty file is the paper's Fig. 1 state. *granflowd --check*
_SCENE_ prints the fully resolved scene with one comment per key; *--set*
_KEY=VALUE_ overrides one dotted key. Unknown keys, wrong types, values out of
range, duplicate keys, aliases and bad YAML are refused with exit status 2 and
one sentence naming the file, line, key and the allowed range.

Units: box side L = 1, shear rate γ = 1, disk mass 1; σ = sqrt(4ν/(πN)) is the
disk diameter. Without shear the initial T = 1 sets the time unit.

# KEYS

*name* (string, default usf-nu0.50-e0.70)
	Scene name: A-Z a-z 0-9 . \_ - + only. Used in file names and replies.

*particles.count* (integer, 1024; 2 ... 10^8)
	Number of disks N.

*particles.area\_fraction* (number, 0.5; open interval (0, π/(2√3) = 0.9069))
	Area fraction ν.

*particles.init* (random | lattice, random)
	Random sequential addition up to ν = 0.45; above that, or with lattice,
	the densest near-triangular lattice that fits (random vacancies), then
	melted.

*particles.temperature* (number > 0, 1)
	Initial granular temperature of the Gaussian velocity part [σ²γ²].

*particles.melt* (number ≥ 0, 20)
	Elastic unsheared collisions per disk after a lattice start.

*collisions.restitution* (number in [0, 1], 0.7)
	Normal coefficient of restitution e.

*collisions.tc\_time* (number ≥ 0, 1e-6)
	TC model: a disk that collided less than this time ago [1/γ] collides
	elastically; 0 disables it.

*shear.rate* (number ≥ 0, 1)
	Lees-Edwards shear rate γ; 0 is a periodic box without shear.

*run.seed* (unsigned 64-bit integer, 42)
	Seed of the GSL MT19937 generator.

*run.equilibrate* (number ≥ 0, 1000)
	Collisions per disk before measuring.

*run.measure* (number ≥ 0, 15000)
	Collisions per disk measured; 0 runs until stopped.

*run.target\_error* (mapping average → number > 0, {})
	Stop measuring once every listed average has reached this standard
	error, e.g. {N1: 0.005}. The averages must be measured by the
	observables listed.

*run.until\_time* (number ≥ 0, 0)
	The run ends at this simulated time (in 1/γ), whatever it has measured,
	or at run.measure, whichever comes first; 0 is off.

*run.stop\_after\_crystal* (number ≥ 0, 0)
	The run ends once a crystal episode has held this long (in 1/γ) since
	its onset; needs crystal in observables; 0 is off.

*observables* (list, [temperature, shear\_rate, stress, collision\_angles])
	What is computed: temperature, shear\_rate, stress, pair\_distribution,
	collision\_angles, crystal. Anything not listed costs nothing.

*sampling.series\_every* (integer, 400; 1 ... 10^15)
	Collisions between points of the T(t) and γ\_cal(t) series.

*sampling.profile\_bins* (integer, 20; 2 ... 100000)
	Slabs across y for γ\_cal and the profiles.

*sampling.gr\_rmax* (number, 5; (1, 1000])
	Range of g(r) [σ].

*sampling.gr\_bins* (integer, 200; 1 ... 100000)
	Bins of g(r).

*sampling.angle\_bins* (integer, 72; 1 ... 100000)
	Bins of C(θ) on [0, π).

*snapshots.every\_collisions* (number ≥ 0, 1e6)
	Collisions between snapshots; 0: only on request.

*snapshots.every\_seconds* (number ≥ 0, 0)
	Wall-clock seconds between snapshots; 0: off.

*snapshots.keep* (integer, 3; 2 ... 1000)
	Newest snapshots kept.

# EXAMPLE

```
name: usf-nu0.70-e0.70
particles: {count: 1024, area\_fraction: 0.7}
collisions: {restitution: 0.7}
run: {equilibrate: 1000, measure: 15000}
observables: [temperature, shear\_rate, stress, collision\_angles, pair\_distribution, crystal]
```

# FILES

/etc/granflow/scenes/ (with *--prefix=/usr*; $prefix/etc/granflow/scenes
otherwise, e.g. /usr/local/etc/granflow/scenes) holds the shipped scenes and
the scenes of the unit granflowd@.service.

# SEE ALSO

*granflowd*(1), *granflow-sweep*(1); docs/scene.md of the source tree.
