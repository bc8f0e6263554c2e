"""``files.npz_bytes``: the .npz files it writes directly are np.savez's, member for member."""

import io
import zipfile

import numpy as np

from tslip_opt.files import npz_bytes


def _savez(arrays: dict) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def test_npz_members_are_those_of_np_savez_and_load_alike():
    """Every kind of array a result file holds (and a few more: Fortran order, strided views,
    big-endian, empty, 0-d, text, complex) is the same member as np.savez's, the zip's CRCs
    check, and np.load reads the same arrays, dtypes and memory order back."""
    rng = np.random.default_rng(0)
    arrays = {
        "state": rng.normal(size=(899, 6)),
        "hip": rng.normal(size=(2, 899)).T,  # F-contiguous, as the trajectory's (n, 2) arrays
        "fortran": np.asfortranarray(rng.normal(size=(5, 3))),
        "strided": rng.normal(size=(2, 3, 4))[:, ::2],
        "phase": np.arange(7),
        "flags": np.array([True, False]),
        "small_int": np.arange(3, dtype=np.int8),
        "big_endian": np.arange(3, dtype=">f8"),
        "columns": np.array("t, phase, state"),
        "names": np.array(["compression", "flight"]),
        "empty": np.zeros((0, 3)),
        "scalar": np.float64(2.5),
        "list": [1.0, 2.0],
        "complex": np.array([1 + 2j]),
        "case/with/slashes": np.ones(2),
    }
    ours, theirs = npz_bytes(arrays), _savez(arrays)
    with zipfile.ZipFile(io.BytesIO(ours)) as a, zipfile.ZipFile(io.BytesIO(theirs)) as b:
        assert a.testzip() is None
        assert a.namelist() == b.namelist() == [f"{k}.npy" for k in arrays]
        for name in b.namelist():
            assert a.read(name) == b.read(name), name
    with np.load(io.BytesIO(ours)) as a, np.load(io.BytesIO(theirs)) as b:
        for key in arrays:
            assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
            assert np.array_equal(a[key], b[key]), key
            assert a[key].flags.f_contiguous == b[key].flags.f_contiguous, key


def test_what_the_direct_writer_does_not_make_is_np_savez_s_file():
    """Object arrays (pickled) and non-ASCII keys go through np.savez itself."""
    for arrays in ({"o": np.array([{"a": 1}], dtype=object)}, {"café": np.ones(2)}):
        ours = npz_bytes(arrays)
        with np.load(io.BytesIO(ours), allow_pickle=True) as f:
            (key,) = arrays
            assert f[key].tolist() == np.asarray(arrays[key]).tolist()
        with zipfile.ZipFile(io.BytesIO(ours)) as a:
            assert a.testzip() is None
