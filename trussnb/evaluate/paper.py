"""The published numbers we compare with (the paper's Tables 2–5).

Transcribed from the paper (``shared/seed``); the paper prints Tables 3 and 4
for the undamaged case and damage cases 1–5 only. Nothing here is an input
of the pipeline: these are only shown beside our results by the report.
"""
from __future__ import annotations

__all__ = ["TABLE2", "TABLE3", "TABLE3_METHODS", "TABLE3_MEAN_PROPOSED", "TABLE4", "TABLE5"]

#: Table 2 (undamaged case): initial and optimised bay sizes [m], depth
#: interpolation points and error std [m].
TABLE2 = {
    "initial": {"longitudinal [m]": 0.3937, "lateral [m]": 0.3937, "vertical [m]": 0.4,
                "depth interpolation points": 2, "error std [m]": 4.7503e-4},
    "optimised": {"longitudinal [m]": 0.3925, "lateral [m]": 0.3593, "vertical [m]": 0.4226,
                  "depth interpolation points": 21177, "error std [m]": 1.0923e-4},
}

#: Table 3's columns, in the paper's order, as named in ``displacement.nc``.
TABLE3_METHODS = ("HA/TR", "OPTME/TR", "OPTME/INV", "HA/OPTTR", "OPTME/OPTTR", "proposed")

#: Table 3: error std [1e-4 m] per case and method (cases the paper prints).
TABLE3 = {
    "undamaged": (4.04, 4.53, 4.75, 2.64, 2.04, 1.09),
    "damage01": (4.45, 4.57, 4.78, 2.50, 2.01, 1.16),
    "damage02": (4.59, 4.45, 4.58, 2.61, 2.09, 1.27),
    "damage03": (4.49, 4.90, 4.84, 2.60, 2.13, 1.48),
    "damage04": (3.92, 4.93, 4.90, 2.51, 2.17, 1.53),
    "damage05": (4.57, 5.07, 5.13, 2.55, 2.23, 1.76),
}
#: The proposed method's mean over all 11 cases [m], as the paper states it.
TABLE3_MEAN_PROPOSED = 1.4256e-4

#: Table 4 (first 1200 samples): per case and vertical mode,
#: (exact frequency [Hz], identified frequency [Hz], MAC).
TABLE4 = {
    "undamaged": ((7.97, 7.97, 1.00), (26.72, 26.72, 1.00), (52.27, 51.80, 0.99)),
    "damage01": ((7.73, 7.73, 1.00), (26.25, 26.25, 0.97), (52.27, 51.80, 0.99)),
    "damage02": ((7.97, 7.97, 1.00), (26.72, 26.72, 1.00), (51.09, 51.09, 0.99)),
    "damage03": ((7.73, 7.73, 1.00), (26.72, 26.72, 1.00), (51.09, 51.09, 1.00)),
    "damage04": ((7.97, 7.97, 1.00), (26.72, 26.72, 1.00), (52.27, 51.80, 0.99)),
    "damage05": ((7.73, 7.73, 1.00), (26.25, 26.19, 0.96), (51.09, 51.09, 0.99)),
}

#: Table 5: the twin before and after tuning.
TABLE5 = {
    "E [GPa]": (18.5, 18.87), "G [GPa]": (79.3, 75.34), "rho [kg/m3]": (8000.0, 8120.0),
    "f1 [Hz]": (7.951, 7.9707), "f2 [Hz]": (26.910, 26.9764), "f3 [Hz]": (53.670, 53.8019),
    "experiment [Hz]": (7.97, 26.7, 51.8),
}
