"""The image tests' faster median and block means give numpy's and OpenCV's bits."""

import cv2
import numpy as np
import pytest

from mocap.views.numeric import block_means, median


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_median_is_numpys_to_the_bit(dtype):
    rng = np.random.default_rng(4)
    for n in [1, 2, 3, 4, 5, 6347, 6348]:
        values = (rng.normal(1.0, 0.3, n) * rng.integers(1, 4, n)).astype(dtype)
        values[: n // 3] = values[0]  # ties
        assert median(values) == float(np.median(values)), n
    grid = rng.random((69, 91)).astype(dtype)
    assert median(grid[1::3, 1::3]) == float(np.median(grid[1::3, 1::3]))  # a strided view
    grid[5, 7] = np.nan
    assert np.isnan(median(grid)) and np.isnan(np.median(grid))
    assert median(np.arange(7)) == float(np.median(np.arange(7)))  # integers: numpy's own


@pytest.mark.parametrize("shape", [(480, 640, 3), (720, 1280, 3), (120, 96), (61, 90, 3)])
@pytest.mark.parametrize("step", [2, 4, 8])
def test_block_means_are_opencvs_area_resize(shape, step):
    """Blocks of 4 or 8 that divide the sides come from float32 halvings; others from
    cv2.resize itself: the same uint8 means either way."""
    rng = np.random.default_rng(step)
    image = rng.integers(0, 256, shape, dtype=np.uint8)
    image[: shape[0] // 2] = rng.integers(0, 2, image[: shape[0] // 2].shape) * 255  # edges
    h, w = shape[:2]
    expected = cv2.resize(image, (-(-w // step), -(-h // step)), interpolation=cv2.INTER_AREA)
    got = block_means(image, step)
    assert got.dtype == np.uint8 and got.shape == expected.shape
    np.testing.assert_array_equal(got, expected)
