granflow-plot(1)

# NAME

granflow-plot - pictures of a granflow run from a snapshot or results.h5

# SYNOPSIS

*granflow-plot* disks _SNAPSHOT.h5_ [--color psi6|energy] [-o _PNG_] [--size _WxH_]

*granflow-plot* series|gr|ctheta|profiles|crystal _RESULTS.h5_ [-o _PNG_] [--size _WxH_]

*granflow-plot* --version

# DESCRIPTION

Writes one PNG per call (default 1200x900 pixels at 150 dpi, beside the input:
results-gr.png). It reads only the documented HDF5 layout (docs/files.md), so
it needs Python 3 with matplotlib, h5py and numpy but no granflow.

*disks*
	The disks of a snapshot (diameter σ) coloured by |ψ6| or by the granular
	energy, with the box and the Lees-Edwards image offset (Figs. 1a, 4, 10a).

*series*
	T(t) and γ\_cal(t) (Fig. 1b).

*gr*
	g(r) with its error band (Fig. 5); the scene must list pair\_distribution.

*ctheta*
	Polar C(θ) with the theory (Figs. 7, 8, 10d); needs collision\_angles.

*profiles*
	u(y), crystalline and area fraction against y (Fig. 10b-c); needs crystal.

*crystal*
	Crystal status, fraction, ψ6 and the band against time; needs crystal.

# EXIT STATUS

*0* written; *1* the file lacks what the picture needs (the message names the
element and the observable); *2* bad arguments or an unreadable file.

# SEE ALSO

*granflowd*(1), *granflow-sweep*(1)
