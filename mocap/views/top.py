"""The overhead camera's body orientation (the paper's TPM, eqs. 2 and 3).

Arms are removed by a morphological opening with the cross structuring element
{(0,0), (±1,0), (0,±1)} repeated 7 times; the principal axis of the remaining
region's second moments is the shoulder line; the body faces along its normal.
"""

from __future__ import annotations

import cv2
import numpy as np

CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
OPEN_ITERATIONS = 7


def remove_arms(mask: np.ndarray, iterations: int = OPEN_ITERATIONS) -> np.ndarray:
    """Opening with the paper's cross element, ``iterations`` erosions then dilations.

    Args:
        mask: (H, W) uint8 0/255 silhouette.
    Returns:
        (H, W) uint8 0/255, the trunk and head without thin limbs.
    """
    return cv2.morphologyEx(mask, cv2.MORPH_OPEN, CROSS, iterations=iterations)


def principal_axis(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centroid and major axis of a region by its second moments (eqs. 2 and 3).

    The slope is the paper's ``grad = (m + sqrt(m^2 + 4 M11^2)) / (2 M11)`` with
    ``m = M02 - M20``; when ``M11 = 0`` the axis is the image x or y axis, whichever
    has the larger moment.

    Args:
        mask: (H, W) uint8 region.
    Returns:
        centroid (2,) float64 pixels, axis (2,) float64 unit vector in the image
        (x, y) along the major axis (sign arbitrary, normalised to x >= 0), and the
        elongation ``sqrt(lambda_max / lambda_min)`` (1 = round); NaN for an empty mask.
    """
    m = cv2.moments(mask, binaryImage=True)
    if m["m00"] <= 0:
        return np.full(2, np.nan), np.full(2, np.nan), float("nan")
    g = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    m20, m02, m11 = m["mu20"], m["mu02"], m["mu11"]
    if abs(m11) < 1e-9 * max(m20, m02, 1.0):
        axis = np.array([1.0, 0.0]) if m20 >= m02 else np.array([0.0, 1.0])
    else:
        mm = m02 - m20
        grad = (mm + np.sqrt(mm * mm + 4.0 * m11 * m11)) / (2.0 * m11)
        axis = np.array([1.0, grad]) / np.hypot(1.0, grad)
    if axis[0] < 0 or (axis[0] == 0 and axis[1] < 0):
        axis = -axis
    common = np.sqrt(((m20 - m02) / 2) ** 2 + m11**2)
    lmax, lmin = (m20 + m02) / 2 + common, (m20 + m02) / 2 - common
    return g, axis, float(np.sqrt(lmax / max(lmin, 1e-9)))
