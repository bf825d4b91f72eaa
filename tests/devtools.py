"""Headless Chromium through the Chrome DevTools protocol: commands, screenshots, pixel counts.

Shared by the web-viewer test (tests/io/test_rerun_web.py) and its benchmark (bench/viz.py).
"""

from __future__ import annotations

import base64
import io
import json
import time
import urllib.request

import numpy as np


class DevTools:
    """The DevTools protocol of a Chromium listening on 127.0.0.1:port, over a websocket:
    a command, its reply; screenshots."""

    def __init__(self, port: int, timeout: float = 60.0) -> None:
        import websocket
        deadline = time.monotonic() + 30                 # a hang guard for the browser's start
        while True:
            try:
                with urllib.request.urlopen(f'http://127.0.0.1:{port}/json') as reply:
                    pages = [p for p in json.load(reply) if p.get('type') == 'page']
                if pages:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError('Chromium gave no DevTools page')
            time.sleep(0.3)
        self.ws = websocket.create_connection(pages[0]['webSocketDebuggerUrl'],
                                              timeout=timeout, suppress_origin=True)
        self.next_id = 0

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        self.ws.send(json.dumps({'id': self.next_id, 'method': method, 'params': params}))
        while True:
            reply = json.loads(self.ws.recv())
            if reply.get('id') == self.next_id:
                return reply.get('result', {})

    def screenshot(self) -> tuple[bytes, np.ndarray]:
        """The page as PNG bytes and as an (h, w, 3) int array."""
        import matplotlib.image
        data = base64.b64decode(self.call('Page.captureScreenshot', format='png')['data'])
        image = matplotlib.image.imread(io.BytesIO(data), format='png')[..., :3]
        return data, (image * 255).astype(np.int16)


def pixels_of(image: np.ndarray, rgb: tuple[int, int, int], tol: int = 40) -> int:
    """Pixels of image within tol of the colour rgb in every channel."""
    return int(np.sum(np.all(np.abs(image - np.array(rgb)) <= tol, axis=-1)))


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    import socket
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def wait_for_port(port: int, timeout: float = 60.0) -> None:
    """Until something listens on 127.0.0.1:port (RuntimeError after timeout [s])."""
    import socket
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(('127.0.0.1', port)) == 0:
                return
        time.sleep(0.2)
    raise RuntimeError(f'nothing listens on 127.0.0.1:{port}')
