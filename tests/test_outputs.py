"""The one rule for every file a command writes: sct_sim.fileio.check_outputs."""

import shutil

import pytest

from sct_sim.demos import DEMO_FILE
from sct_sim.errors import InvalidInputError
from sct_sim.fileio import JSON_REPORT, PNG_FILE, check_outputs
from sct_sim.resources import DEFAULT_SCT, SHIPPED_DEMOS
from sct_sim.sct.template import SCT_FILE
from sct_sim.trials.output import OUTPUT_KINDS

PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 16

# ------------------------------------------------------------------ the rule itself
KINDS = {
    "SCT": (SCT_FILE, lambda p: shutil.copy(DEFAULT_SCT, p)),
    "demos": (DEMO_FILE, lambda p: shutil.copy(SHIPPED_DEMOS, p)),
    "PNG": (PNG_FILE, lambda p: p.write_bytes(PNG)),
    "report": (JSON_REPORT, lambda p: p.write_text('{"rows": []}')),
    "trials JSON": (OUTPUT_KINDS["json"][0],
                    lambda p: p.write_text('{"config": {}, "summary": {}, "trials": []}')),
    "trials CSV": (OUTPUT_KINDS["csv"][0], lambda p: p.write_text("seed,success,reason,time_s,"
                   "path_length_m,finger_table_contacts,trigger_time_s,max_lift_m,max_tilt_deg,"
                   "object_x,object_y,object_moved_m\n1,True,,1,1,0,1,1,1,1,1,0\n")),
}  # fmt: skip


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("existing", KINDS)
def test_an_existing_file_is_replaced_only_by_its_own_kind(kind, existing, tmp_path):
    path = tmp_path / "f"
    KINDS[existing][1](path)
    same = kind == existing or (kind == "report" and existing == "trials JSON")
    if same:
        assert check_outputs([("--o", path, KINDS[kind][0])]) == {"--o": path}
    else:
        with pytest.raises(InvalidInputError, match="refusing to replace a file that is not"):
            check_outputs([("--o", path, KINDS[kind][0])])


def test_what_is_not_a_regular_file_is_never_replaced(tmp_path):
    with pytest.raises(InvalidInputError, match="--o /dev/null: is not a regular file"):
        check_outputs([("--o", "/dev/null", JSON_REPORT)])
    with pytest.raises(InvalidInputError, match="is a directory"):
        check_outputs([("--o", tmp_path, JSON_REPORT)])
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(InvalidInputError, match=r"a_file/x: cannot write \(Not a directory\)"):
        check_outputs([("--o", blocker / "x", JSON_REPORT)])
