"""Deciding that a pose is singular, from the singular values of J_rigid."""

from __future__ import annotations

import numpy as np

from upspu_pin.errors import SingularConfigurationError

#: A pose is singular when sigma_min <= SINGULAR_RTOL * sigma_max.
#:
#: K = J^T Kq J has condition number cond(J)^2, so the identity C K = I holds
#: only to about cond(J)^2 * 1e-16. With cond(J) < 1e6 every compliance the
#: package returns is accurate to better than 1e-9 relative and C K = I to
#: about 1e-4; beyond that a pose is reported as singular.
SINGULAR_RTOL = 1e-6


def check_regular(sigma: np.ndarray) -> None:
    """Raise if the singular values (largest first) show a singular pose.

    Raises:
        SingularConfigurationError: sigma_min <= SINGULAR_RTOL * sigma_max;
            the error carries sigma_min.
    """
    smax, smin = float(sigma[0]), float(sigma[-1])
    threshold = SINGULAR_RTOL * smax
    if not smin > threshold:  # also catches NaN
        raise SingularConfigurationError(smin, smax, threshold)
