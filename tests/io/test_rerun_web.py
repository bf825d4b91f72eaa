"""The dashboard in Rerun's web viewer, served on 127.0.0.1 and opened in headless Chromium.

The screenshot (kept in test-artifacts/rerun_dashboard.png) must show the four series in
their colours, i.e. the plots hold data, not an empty layout, and the paper's two bands in
theirs (drawn in the spectrum and the spectrogram). `make test` installs Chromium
with apt where it runs as root (as on CI); elsewhere this test skips and says why.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
import urllib.parse
import urllib.request

import pytest

from conftest import REPO, VENV_BIN
from devtools import DevTools, free_port, pixels_of, wait_for_port

CHROMIUM = shutil.which('chromium') or shutil.which('chromium-browser')
ARTIFACTS = REPO / 'test-artifacts'
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason='Chromium is not installed (make test installs it with apt when '
    'run as root; otherwise: apt-get install chromium)')


def _plotted(counts: dict[str, int]) -> bool:
    """x, v and p oscillate (thousands of pixels of their colour); Q is one flat line."""
    return all(n > (50 if label.startswith('flow') else 2000) for label, n in counts.items())


@pytest.fixture
def dashboard_rrd(tmp_path):
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import LPM, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.integrate.session import simulate_rodas
    from valve_twin.io.rerun_views import DashboardLogger, open_stream
    traj = simulate_rodas(ValveModel(ValveParams().replace(mass=0.0205)),
                          constant_flow(100 * LPM), 0.1)
    path = tmp_path / 'dashboard.rrd'
    logger = DashboardLogger(open_stream(f'save:{path}'))
    logger.trajectory(traj.t, traj.y, traj.q)
    logger.alarm(0.02, True, 'chatter alarm raised: periodic, 744 Hz')
    logger.close()
    return path


def test_the_web_viewer_shows_the_dashboard_with_data(tmp_path, dashboard_rrd):
    from valve_twin.io.rerun_views import BAND_COLORS, SIGNALS
    web, grpc, cdp = free_port(), free_port(), free_port()
    viewer = subprocess.Popen([str(VENV_BIN / 'rerun'), '--serve-web', '--bind', '127.0.0.1',
                               '--web-viewer-port', str(web), '--port', str(grpc),
                               str(dashboard_rrd)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)   # the wrapper script starts the binary
    chrome = None
    try:
        wait_for_port(web)
        chrome = subprocess.Popen(
            [CHROMIUM, '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
             '--no-first-run', '--disable-background-networking', '--disable-component-update',
             '--disable-sync', f'--user-data-dir={tmp_path / "chrome"}',
             f'--remote-debugging-port={cdp}', '--remote-debugging-address=127.0.0.1',
             '--remote-allow-origins=*', '--window-size=1600,1000', 'about:blank'],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        tools = DevTools(cdp)
        source = urllib.parse.quote(f'rerun+http://127.0.0.1:{grpc}/proxy', safe='')
        tools.call('Page.enable')
        tools.call('Page.navigate', url=f'http://127.0.0.1:{web}/?url={source}')
        deadline, counts = time.monotonic() + 90, {}
        while time.monotonic() < deadline:
            time.sleep(3)
            png, image = tools.screenshot()
            counts = {s.label: pixels_of(image, s.color) for s in SIGNALS}
            if _plotted(counts):
                break
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / 'rerun_dashboard.png').write_bytes(png)
        assert _plotted(counts), \
            f'series colours in the screenshot (pixels): {counts}; see {ARTIFACTS}'
        assert float(image.std()) > 10.0                      # not a blank page
        bands = {name: pixels_of(image, rgb, tol=30) for name, rgb in BAND_COLORS.items()}
        assert all(n > 100 for n in bands.values()), f'band colours (pixels): {bands}'
    finally:
        for proc in (chrome, viewer):          # the whole process group: Chromium's
            if proc is not None:               # renderers, the viewer binary under its
                _stop_group(proc)              # wrapper script


def _stop_group(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=10)
            time.sleep(0.5)                    # let the group's other members go too
        except subprocess.TimeoutExpired:
            continue
