"""The masked box blur that hides render noise in the light passes."""

import numpy as np

from toon_core.styles.smoothing import masked_box_blur


def test_box_blur_matches_a_direct_average_and_never_wraps():
    rng = np.random.default_rng(3)
    image = rng.random((9, 11), dtype=np.float32)
    mask = rng.random((9, 11)) < 0.7
    blurred = masked_box_blur(image, 2, mask)
    for y in range(9):
        for x in range(11):
            if not mask[y, x]:
                assert blurred[y, x] == image[y, x]
                continue
            window = (slice(max(y - 2, 0), y + 3), slice(max(x - 2, 0), x + 3))
            expected = image[window][mask[window]].mean()
            assert abs(blurred[y, x] - expected) < 1e-5


def test_colour_images_blur_per_channel_and_radius_zero_is_identity():
    image = np.zeros((5, 5, 3), np.float32)
    image[2, 2] = (9, 18, 27)
    mask = np.ones((5, 5), bool)
    blurred = masked_box_blur(image, 1, mask)
    assert blurred[2, 2].tolist() == [1, 2, 3] and blurred[0, 0].tolist() == [0, 0, 0]
    assert masked_box_blur(image, 0, mask) is image


def test_box_sums_match_direct_sums_for_every_small_size_and_radius():
    from toon_core.styles.smoothing import _box_sum

    rng = np.random.default_rng(0)
    for length in range(1, 14):
        for radius in range(0, 8):
            values = rng.random((3, length)).astype(np.float32)
            expected = np.array([[row[max(0, i - radius):i + radius + 1].sum() for i in range(length)] for row in values])
            np.testing.assert_allclose(_box_sum(values, radius, 1), expected, atol=1e-5)  # running sums
            np.testing.assert_allclose(_box_sum(values.T.copy(), radius, 0), expected.T, atol=1e-5)  # shifts
            counts = (values > 0.5).astype(np.uint8)
            expected_counts = [[row[max(0, i - radius):i + radius + 1].sum() for i in range(length)] for row in counts]
            assert _box_sum(counts, radius, 1).tolist() == expected_counts
