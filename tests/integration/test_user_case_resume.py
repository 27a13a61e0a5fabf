"""A user case without a baseline visit is complete after one batch run.

Stage 06 writes no damage dataset for such a case (nothing to compare with); the
batch's completeness check must not expect one, or the case reruns on every
batch. The user's files come from a quick field-world render
(``tests/integration/test_user_case.py``'s fixture), the case the cheapest a user can make:
the video and the two point files (coordinates, no structure file).
"""
import pytest

from tests.integration.test_user_case import _edit, user_files  # noqa: F401  (the fixture)

pytestmark = pytest.mark.slow   # a field-world render and a batch on a user case


@pytest.fixture()
def outputs(tmp_path, monkeypatch):
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path / "outputs"))
    return tmp_path / "outputs"


def test_a_user_case_without_a_baseline_is_up_to_date_after_its_run(user_files,  # noqa: F811
                                                                     outputs, tmp_path):
    from trussnb.run.batch import plan, read_stamp, run_batch
    from trussnb.stages.user_case import new_case

    def no_node(rows):                   # X, Y, Z given: no structure file needed
        return [{k: v for k, v in r.items() if k != "node"} for r in rows]
    control = _edit(user_files["control"], tmp_path / "control.csv", no_node)
    measurement = _edit(user_files["measurement"], tmp_path / "measurement.csv", no_node)
    new_case("solo", user_files["video"], control, measurement)
    user = {"world.name": "user"}
    summaries, _, results = run_batch(["solo"], "quick", jobs=1, settings=user, report=False,
                                      progress=False, log=lambda *a: None)
    failed = [(r.notebook, r.cell, r.error) for r in results if not r.ok]
    assert not failed and [s.status for s in summaries] == ["passed"], failed
    folder = outputs / "user" / "quick" / "solo"
    assert not (folder / "damage.nc").exists()          # nothing to compare with
    assert "damage.nc" not in read_stamp("solo", "quick", "user")["outputs"]
    tasks, fp, up_to_date = plan(["solo"], "quick", settings=user)
    assert fp["solo"]["reason"] is None and tasks == [] and up_to_date == ["solo"]
