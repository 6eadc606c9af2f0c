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
