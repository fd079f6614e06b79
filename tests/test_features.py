"""The feature cache: computed once per image content and parameters, optionally on disk."""

import numpy as np
import pytest

from fusebench.errors import InputError
from fusebench.metrics.features import CACHE_DIGEST, FeatureCache, image_digest


def gradient_x(image, *, scale=1.0):
    return np.diff(image, axis=1) * scale


def test_same_content_is_computed_once():
    cache = FeatureCache()
    image = np.arange(20.0).reshape(4, 5)
    first = cache.get("gx", gradient_x, image)
    second = cache.get("gx", gradient_x, image.copy())  # another array, same content
    assert second is first
    assert cache.computed["gx"] == 1
    np.testing.assert_array_equal(first, np.ones((4, 4)))


def test_parameters_and_content_are_part_of_the_key():
    cache = FeatureCache()
    image = np.arange(20.0).reshape(4, 5)
    np.testing.assert_array_equal(
        cache.get("gx", gradient_x, image, scale=2.0), np.full((4, 4), 2.0)
    )
    cache.get("gx", gradient_x, image, scale=1.0)
    cache.get("gx", gradient_x, image + 1)
    cache.get("gx", gradient_x, image.astype(np.float32))
    assert cache.computed["gx"] == 4


def test_digest_tells_shape_and_dtype_apart():
    image = np.zeros((4, 6))
    for algorithm in ("blake2b", CACHE_DIGEST):
        digest = image_digest(image, algorithm)
        assert digest != image_digest(image.reshape(6, 4), algorithm)
        assert digest != image_digest(image.astype(np.float32), algorithm)
        assert digest == image_digest(np.zeros((4, 6)), algorithm)


def test_disk_cache_is_reused_by_a_new_cache(tmp_path):
    image = np.arange(12.0).reshape(3, 4)
    FeatureCache(tmp_path).get("gx", gradient_x, image)
    later = FeatureCache(tmp_path)
    np.testing.assert_array_equal(later.get("gx", gradient_x, image), np.ones((3, 3)))
    assert later.computed["gx"] == 0


def test_damaged_disk_entry_is_recomputed(tmp_path):
    image = np.arange(12.0).reshape(3, 4)
    FeatureCache(tmp_path).get("gx", gradient_x, image)
    for entry in tmp_path.glob("*.pkl"):
        entry.write_bytes(b"garbage")
    again = FeatureCache(tmp_path)
    np.testing.assert_array_equal(again.get("gx", gradient_x, image), np.ones((3, 3)))
    assert again.computed["gx"] == 1


def test_digest_is_remembered_per_array_object():
    cache = FeatureCache()
    image = np.arange(12.0).reshape(3, 4)
    assert cache.digest(image) == image_digest(image, CACHE_DIGEST)
    assert id(image) in cache._digests
    other = image + 0  # equal content, another object: same digest, computed afresh
    assert cache.digest(other) == cache.digest(image)


def sum_of(images):
    return sum(images)


def test_a_tuple_of_images_is_keyed_by_each_image():
    cache = FeatureCache()
    first, second = np.arange(20.0).reshape(4, 5), np.ones((4, 5))
    value = cache.get("sum", sum_of, (first, second))
    assert cache.get("sum", sum_of, (first.copy(), second.copy())) is value  # same contents
    np.testing.assert_array_equal(value, first + 1)
    cache.get("sum", sum_of, (second, first))  # the order is part of the key
    cache.get("sum", sum_of, (first,))  # a one-tuple is not the image itself
    cache.get("sum", sum_of, first)
    assert cache.computed["sum"] == 4
    # each part's digest is remembered: a tuple is not stacked and hashed as a whole
    assert {id(first), id(second)} <= set(cache._digests)


def test_an_array_is_validated_once(monkeypatch):
    from fusebench.metrics import features

    checks = []
    real_check = features.check_image
    monkeypatch.setattr(
        features, "check_image", lambda image, name: checks.append(name) or real_check(image, name)
    )
    cache = FeatureCache()
    image = np.zeros((4, 5))
    # a read-only view of it (the caller's array stays writeable), the same one every time
    view = cache.checked_image(image, "source 1")
    assert view.base is image and not view.flags.writeable and image.flags.writeable
    assert cache.checked_image(image, "source 1") is view
    assert checks == ["source 1"]
    bad = np.full((4, 5), np.nan)
    for _ in range(2):  # a failed check is not remembered
        with pytest.raises(InputError, match="source 2"):
            cache.checked_image(bad, "source 2")
    # an array converted on the way (integers to float64) is checked every time
    levels = np.zeros((4, 5), dtype=np.uint8)
    assert cache.checked_image(levels, "source 3").dtype == np.float64
    cache.checked_image(levels, "source 3")
    assert checks == ["source 1", "source 2", "source 2", "source 3", "source 3"]
