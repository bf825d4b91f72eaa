"""A stopped subscriber against the live graph: `valve-twin up --record` with the recorder
SIGSTOPped for a while mid-run.

Starts `valve-twin up --duration D --record TMP.mcap --json`, waits until the recording
grows (the graph runs and the recorder writes), stops the recorder child (SIGSTOP, found
among the launcher's children with psutil) for --stop seconds, resumes it (SIGCONT) and
reads the run summary: the sim's achieved RTF and overruns (whether the stalled reader
slowed the sim) and the recorder's own count of what it lost. Extra environment for the
run: --env NAME=VALUE (repeatable), e.g. to compare DDS settings.

    .venv/bin/python bench/stalled_recorder.py [--duration 15] [--stop 5] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

import psutil

REPO = Path(__file__).resolve().parents[1]


def _recorder(launcher: psutil.Process) -> psutil.Process | None:
    try:
        children = launcher.children()
    except psutil.Error:          # a process of the machine ended while psutil looked
        return None
    for child in children:
        try:
            if 'record_node' in ' '.join(child.cmdline()):
                return child
        except psutil.Error:
            pass
    return None


def run(duration: float, stop_s: float, extra_env: dict[str, str], domain: int,
        keep: str | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(keep) if keep else Path(tmp) / 'x.mcap'
        env = {**os.environ, **extra_env}
        proc = subprocess.Popen(
            [sys.executable, '-m', 'valve_twin.cli', 'up', '--duration', str(duration),
             '--record', str(path), '--json', '--domain-id', str(domain)],
            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        launcher = psutil.Process(proc.pid)
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:   # the recorder writes
            if path.exists() and path.stat().st_size > 200_000:
                break
            time.sleep(0.1)
        rec = None
        while rec is None and proc.poll() is None and time.monotonic() < deadline:
            rec = _recorder(launcher)
        stopped_at = None
        if rec is not None and proc.poll() is None:
            rec.send_signal(signal.SIGSTOP)
            stopped_at = time.monotonic()
            time.sleep(stop_s)
            rec.send_signal(signal.SIGCONT)
        out, err = proc.communicate(timeout=duration + 120)
    try:
        summary = json.loads(out)
    except json.JSONDecodeError:
        return {'returncode': proc.returncode, 'stderr_tail': err[-2000:]}
    return {'returncode': proc.returncode, 'env': extra_env, 'stopped_s': stop_s,
            'stopped': stopped_at is not None,
            'rtf_achieved': summary['rtf_achieved'], 'overruns': summary['overruns'],
            'sim_time_s': summary['sim_time_s'], 'duration_s': summary['duration_s'],
            'samples_lost_at_observer': summary['samples_lost'],
            'recorder': summary.get('recorder', {}), 'exit_codes': summary['exit_codes']}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=15.0)
    parser.add_argument('--stop', type=float, default=5.0, help='seconds the recorder stops')
    parser.add_argument('--env', action='append', default=[], metavar='NAME=VALUE')
    parser.add_argument('--domain-id', type=int, default=60)
    parser.add_argument('--json', metavar='OUT')
    parser.add_argument('--keep', metavar='PATH', help='record here and keep the file')
    args = parser.parse_args()
    extra = dict(item.split('=', 1) for item in args.env)
    result = run(args.duration, args.stop, extra, args.domain_id, args.keep)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
