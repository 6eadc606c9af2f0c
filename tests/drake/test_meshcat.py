"""Drake's Meshcat on localhost: the run is drawn and recorded as a self-contained HTML file."""

from urllib.request import urlopen

import pytest

from ivs_drake.drake.run import run_drake
from ivs_drake.drake.visualization import save_recording, start_meshcat
from ivs_drake.scenario import load_scenario


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat()


def test_meshcat_serves_on_localhost(meshcat):
    url = meshcat.web_url()
    assert url.startswith("http://localhost:")
    with urlopen(url, timeout=10) as response:  # the real server answers
        assert response.status == 200
        assert b"meshcat" in response.read().lower()


def test_run_is_recorded_with_its_camera_paths(meshcat, tmp_path):
    run = run_drake(load_scenario("paper"), mode="ideal", meshcat=meshcat)
    assert run.status == "converged", run.message
    assert meshcat.HasPath("/drake/paths/planned")
    assert meshcat.HasPath("/drake/paths/executed")
    assert meshcat.HasPath("/drake/visualizer/ur5e")
    html = save_recording(meshcat, tmp_path / "replay.html").read_text()
    assert len(html) > 1_000_000  # Drake's viewer and the scene are embedded
    assert "<script" in html and "animation" in html.lower()
    assert "http://" not in html.split("<script", 1)[0]  # no external page to fetch


def test_the_workcell_is_drawn_with_the_run(meshcat, tmp_path):
    """A scenario's obstacle and table are in Meshcat's scene (and so in the replay)."""
    from ivs_drake.scenario import with_overrides

    paper = load_scenario("paper")
    cell = {"table": {"top_z_m": 0.0}, "obstacles": [
        {"name": "ball", "shape": "sphere", "radius_m": 0.02,
         "X_WO": {"translation_m": [0.4, 0.4, 0.3], "thetau_rad": [0, 0, 0]}}]}
    run = run_drake(with_overrides(paper, workcell=cell), mode="ideal",
                    controller="ibvs-mean", meshcat=meshcat)
    assert run.status == "converged", run.message
    assert meshcat.HasPath("/drake/visualizer/workcell/ball")
    assert meshcat.HasPath("/drake/visualizer/workcell/table")
