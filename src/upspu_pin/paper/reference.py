"""The numbers that section 4 of Zhang and Wei (2014) prints, as printed.

Zhang, D. and Wei, B., "Comparison and Verification of Several Stiffness
Models for a Family of Parallel Manipulators", CDSR 2014, paper 73.

These are the acceptance data: the package computes every one of them from
the 3ups_pu model and compares (see :mod:`upspu_pin.paper.compare`). The paper
lost some minus signs in print; they are stored here as printed.

Axis orders, as the paper prints them:

* TSM and DSM: passive coordinates (z, theta2, theta3);
* KCM: rows the package calls (theta_y, theta_x, theta_z, x, y, z) in
  ``LOCAL_WORLD_ALIGNED`` at the platform centre (``order="paper"``); the
  paper labels them (theta_x, theta_y, theta_z, x, y, z).
"""

from __future__ import annotations

import math

#: The pose and actuators of section 4.
VARIANT = "3ups_pu"
POSE = (0.66, math.radians(10.0), 0.0)
K_ACTUATOR = 1000.0
C_ACTUATOR = 0.001

TSM_K = ((2872.6, 0.4, 3.7), (0.4, 6.9, 0.3), (3.7, 0.3, 6.8))
TSM_K_DECIMALS = 1
TSM_C = ((0.0003, 0.0, 0.0002), (0.0, 0.1461, 0.0055), (0.0002, 0.0055, 0.1472))

KCM_C = (
    (0.1428, 0.0054, 0.0252, 0.0, 0.0, 0.0002),
    (0.0054, 0.1461, 0.0010, 0.0, 0.0, 0.0),
    (0.0252, 0.0010, 0.0044, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.0002, 0.0, 0.0, 0.0, 0.0, 0.0003),
)
#: The paper's own labels of the KCM rows.
KCM_PAPER_LABELS = ("theta_x", "theta_y", "theta_z", "x", "y", "z")

DSM_K = ((995.2671, 0.1525, 1.2921), (0.1525, 2.3743, 0.0885), (1.2921, 0.0885, 2.3586))
DSM_C = ((0.0010, 0.0001, 0.0006), (0.0001, 0.4218, 0.0159), (0.0006, 0.0159, 0.4249))

#: Decimals of every compliance and of the DSM stiffness.
DECIMALS = 4

#: Table 2: compliance in Z, theta_x, theta_y and their sum, as printed.
TABLE2 = {
    "TSM": (0.0003, 0.1461, 0.1472, 0.2936),
    "KCM": (0.0003, 0.1428, 0.1461, 0.2936),
    "DSM": (0.0010, 0.4218, 0.4249, 0.8477),
}
TABLE2_ROWS = ("Compliance in Z direction", "Compliance in theta_x direction",
               "Compliance in theta_y direction", "Compliance sum")

#: Section 4.4's differences, as printed: (what, value).
DIFFERENCES = (
    ("KCM vs TSM, theta_x: 0.1461 - 0.1428", 0.0033),
    ("KCM vs TSM, theta_y: 0.1472 - 0.1461", 0.0011),
    ("DSM vs TSM, Z: 0.001 - 0.0003", 0.0007),
    ("DSM vs TSM, theta_x: 0.4218 - 0.1461", 0.2757),
    ("DSM vs TSM, theta_y: 0.4249 - 0.1472", 0.2777),
    ("DSM vs TSM, sum: 0.8477 - 0.2936", 0.5541),
)
