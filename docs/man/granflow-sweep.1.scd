granflow-sweep(1)

# NAME

granflow-sweep - run a grid of granflowd state points, locally or on Slurm,
collect them and draw the paper's figures

# SYNOPSIS

*granflow-sweep* run _SWEEP.yaml_ [--out _DIR_] [--jobs _N_] [--slurm ...]

*granflow-sweep* status|collect|figures _DIR_

*granflow-sweep* --version

# DESCRIPTION

A sweep file names a base scene (*granflow-scene*(5)), axes (dotted scene keys
with lists or ranges of values) and extra overrides. *run* runs every
unfinished point as its own *granflowd*(1), at most *--jobs* at once, or
submits them as one Slurm array job with *--slurm*; running the same command
again continues interrupted points and skips finished ones. *status* shows
done, running, failed and pending points; *collect* writes table.csv and
table.h5; *figures* draws the paper's Figs. 2, 3, 6, 9 and the relaxation
models as PNGs with the CSV behind each.

*granflow-sweep --help* and *granflow-sweep* _COMMAND_ *--help* describe
every option. The sweep files of the paper's figures are in
etc/granflow/sweeps/ of the source tree (installed in
$sysconfdir/granflow/sweeps). The reference is docs/sweeps.md.

# EXIT STATUS

*run*: 0 all points done, 1 a point failed, 2 bad input, 3 interrupted.

# SEE ALSO

*granflowd*(1), *granflow-plot*(1)
