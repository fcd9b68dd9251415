"""The numbers that section 4 of Zhang and Wei (2014) prints, as printed.

Zhang, D. and Wei, B., "Comparison and Verification of Several Stiffness
Models for a Family of Parallel Manipulators", CDSR 2014, paper 73.

These are the acceptance data: the package computes every one of them from
the 3ups_pu model and compares (see :mod:`upspu_pin.paper.compare`). They are
stored as printed, signs included: the paper's text sets its minus signs in
the Symbol font (the glyph U+F02D, the same one as in ``B−1`` and
``Pi − bi``), so a text extraction that drops that glyph loses them.
:data:`OPPOSITE_SIGN` lists the entries whose printed sign is opposite to the
package's value; every other sign must match.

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

TSM_K = ((2872.6, 0.4, -3.7), (0.4, 6.9, 0.3), (-3.7, 0.3, 6.8))
TSM_K_DECIMALS = 1
TSM_C = ((0.0003, 0.0, 0.0002), (0.0, 0.1461, -0.0055), (0.0002, -0.0055, 0.1472))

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

DSM_K = ((995.2671, 0.1525, -1.2921), (0.1525, 2.3743, 0.0885), (-1.2921, 0.0885, 2.3586))
DSM_C = ((0.0010, -0.0001, 0.0006), (-0.0001, 0.4218, -0.0159), (0.0006, -0.0159, 0.4249))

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

#: The printed entries whose sign is opposite to the package's value, as
#: ``(section, label)`` of :class:`upspu_pin.paper.compare.Entry`; each
#: off-diagonal pair is listed both ways (the matrices are symmetric). Every
#: other printed sign must match (a printed 0 has no sign).
#:
#: * TSM and DSM (16): exactly the off-diagonal entries of the theta3 row and
#:   column. With theta3 reversed (``S M S``, ``S = diag(1, 1, -1)``) every
#:   printed TSM and DSM entry is reproduced sign for sign, and the printed
#:   K and C are each other's inverses with these signs: the paper's theta3
#:   turns the other way about the U's second axis. At theta3 = 0 that is the
#:   same pose; only the coordinate's direction differs.
#: * KCM (2): C[theta_y, z] (the paper's label C[theta_x, z]), printed
#:   +0.0002 where the package gives -0.000189. The KCM is Cartesian, so the
#:   direction of theta3 does not enter it: this is a lone difference (the
#:   rest of the z row prints as 0, so the print cannot tell it from a
#:   reversed z axis).
OPPOSITE_SIGN: frozenset[tuple[str, str]] = frozenset({
    ("4.1 TSM", "K[z, theta3]"), ("4.1 TSM", "K[theta3, z]"),
    ("4.1 TSM", "K[theta2, theta3]"), ("4.1 TSM", "K[theta3, theta2]"),
    ("4.1 TSM", "C[z, theta3]"), ("4.1 TSM", "C[theta3, z]"),
    ("4.1 TSM", "C[theta2, theta3]"), ("4.1 TSM", "C[theta3, theta2]"),
    ("4.2 KCM", "C[theta_y, z]"), ("4.2 KCM", "C[z, theta_y]"),
    ("4.3 DSM", "K'[z, theta3]"), ("4.3 DSM", "K'[theta3, z]"),
    ("4.3 DSM", "K'[theta2, theta3]"), ("4.3 DSM", "K'[theta3, theta2]"),
    ("4.3 DSM", "C'[z, theta3]"), ("4.3 DSM", "C'[theta3, z]"),
    ("4.3 DSM", "C'[theta2, theta3]"), ("4.3 DSM", "C'[theta3, theta2]"),
})
