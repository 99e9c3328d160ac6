"""Studies: comparisons, effort matching, sampling, the thesis reproduction, sweeps, tuning and benchmarks.

They compute; the faces (:mod:`neuroadapt.faces`) draw, write reports and talk to the user."""
