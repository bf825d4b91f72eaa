"""Point numba's on-disk cache at a folder keyed by a hash of the compiled sources.

numba invalidates a cached function only when the file of the function itself changes,
not when an inlined helper in another module does; a stale cache would then run old
code. Import this module before any `@njit(cache=True)` decoration: unless the user set
NUMBA_CACHE_DIR, the cache lives in $XDG_CACHE_HOME/valve_twin/numba/<hash of the .py
files under core/ and integrate/>, so any edit or upgrade starts a fresh cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_PACKAGE = Path(__file__).resolve().parent
_SOURCES = ('core', 'integrate', 'chaos')


def source_hash() -> str:
    """Short SHA-1 of the sources that numba compiles (names and contents)."""
    digest = hashlib.sha1()
    for sub in _SOURCES:
        for path in sorted((_PACKAGE / sub).glob('*.py')):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    digest.update(numba.__version__.encode())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """The folder numba caches valve_twin's compiled code in."""
    base = Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache')
    return base / 'valve_twin' / 'numba' / source_hash()


if not os.environ.get('NUMBA_CACHE_DIR'):
    numba.config.CACHE_DIR = str(cache_dir())
