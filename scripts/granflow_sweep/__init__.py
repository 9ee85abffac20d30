"""granflow-sweep: sweeps of granflowd state points, locally or on Slurm, and the paper's figures."""
