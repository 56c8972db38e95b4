"""``services.store.StoredNpz``: rows of a stored npz read by slices, from stored and deflated members alike."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.services.store import StoredNpz


@pytest.mark.parametrize("compressed", [False, True])
def test_rows_equal_the_slices_of_the_arrays(tmp_path, compressed):
    rng = np.random.default_rng(0)
    arrays = {"joints": rng.normal(size=(300, 20, 3)).astype(np.float32), "valid": rng.random(300) > 0.5,
              "point_offsets": np.arange(301, dtype=np.int64) * 7, "name": np.array("take")}
    path = tmp_path / "m.npz"
    (np.savez_compressed if compressed else np.savez)(path, **arrays)
    with StoredNpz(path) as z:
        assert z.shape("joints") == (300, 20, 3)
        assert (z.members["joints"][2] is None) == compressed  # a direct file offset only when stored
        for a, b in ((0, 1), (17, 123), (299, 300), (250, 400)):
            assert np.array_equal(z.rows("joints", a, b), arrays["joints"][a:b])
            assert np.array_equal(z.rows("valid", a, b), arrays["valid"][a:b])
        assert np.array_equal(z.whole("point_offsets"), arrays["point_offsets"])
        assert str(z.whole("name")) == "take" and str(z.rows("name", 0, 1)) == "take"


def test_a_member_shorter_than_its_header_is_an_error_not_short_rows(tmp_path):
    import io
    import zipfile

    hdr = io.BytesIO()
    np.lib.format.write_array_header_1_0(hdr, {"descr": "<f4", "fortran_order": False, "shape": (100, 20, 3)})
    path = tmp_path / "m.npz"
    with zipfile.ZipFile(path, "w") as zf:  # a consistent zip whose member holds 10 of its 100 frames
        zf.writestr("joints.npy", hdr.getvalue() + np.zeros((10, 20, 3), np.float32).tobytes())
    with StoredNpz(path) as z:
        assert z.rows("joints", 0, 10).shape == (10, 20, 3)
        with pytest.raises(ValueError, match="truncated"):
            z.rows("joints", 0, 100)
