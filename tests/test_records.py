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
