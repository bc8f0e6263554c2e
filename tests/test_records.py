"""The records of a solve: statuses written as the same strings, certificates and attempts
with named fields (no CasADi needed for the statuses)."""
import json

import pytest

from tslip_opt.statuses import Status

FILE_STRINGS = ["unverified", "success", "not_certified", "not_converged", "timeout",
                "invalid_evaluation", "skipped (inferred)"]


def test_statuses_are_written_as_the_strings_of_the_files():
    assert [s.value for s in Status] == FILE_STRINGS
    for status in Status:
        assert json.loads(json.dumps({"status": status})) == {"status": status.value}
        assert f"{status}" == str(status) == status.value
        assert Status(status.value) is status and status == status.value  # read back from a file


def test_certificate_is_built_by_keyword_only():
    from tslip_opt.verify import Certificate
    with pytest.raises(TypeError):
        Certificate(True, (), 0.0, (), {}, "apex", "apex", ("apex",), True, {}, 0.0, 0.0, {}, "ok")


def test_an_attempt_is_written_as_its_five_values_in_order():
    from tslip_opt.api import Attempt
    attempt = Attempt(strategy="apex (newton)", status="Solve_Succeeded", certified=True,
                      iterations=4, seconds=0.25)
    assert json.loads(json.dumps(attempt)) == ["apex (newton)", "Solve_Succeeded", True, 4, 0.25]


def test_atomic_write_gives_a_new_files_permissions_and_leaves_no_temporary(tmp_path):
    """A written file has the permissions of a new file (0666 less the umask), replaces an
    earlier one whole, and no temporary file stays beside it; a failed write leaves none."""
    import os

    from tslip_opt.files import atomic_write

    previous = os.umask(0o027)
    try:
        atomic_write(tmp_path / "a" / "x.json", b"first")
        atomic_write(tmp_path / "a" / "x.json", b"second")
    finally:
        os.umask(previous)
    path = tmp_path / "a" / "x.json"
    assert path.read_bytes() == b"second" and path.stat().st_mode & 0o777 == 0o640
    with pytest.raises(TypeError):
        atomic_write(tmp_path / "a" / "y.json", "not bytes")
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["x.json"]
