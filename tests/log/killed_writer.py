"""A child process that records steps and waits mid-chunk to be killed (for the SIGKILL tests)."""

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

CHILD = textwrap.dedent(
    """
    import sys
    from bas_acc.log import Recorder

    path, pause_at = sys.argv[1], int(sys.argv[2])
    rec = Recorder(path, {"tau_d": 1.8, "dt": 0.01}).start()
    i = 0
    while True:
        t = i * 0.01
        rec.record_step(
            t, ego_x=18.0 * t, ego_v=18.0, ego_a=0.0, ego_F=200.0,
            lead_id="lead", lead_x=150.0 + 10 * t, lead_v=10.0, lead_a=0.0,
            D=150.0 - 8 * t, time_headway=1.0, h=1.0, z=0.0, beta=0.0,
            u=0.0, F_cmd=200.0, a_cmd=0.0, saturated=False,
            d_actuator=0.0, d_sensor_D=0.0, d_sensor_v=0.0,
        )
        if i == pause_at:
            print(f"{t:.2f}", flush=True)
            sys.stdin.readline()  # wait here, mid-chunk, for the kill
        elif pause_at < 0 and i % 100 == 0:
            print(f"{t:.2f}", flush=True)
        i += 1
    """
)


def start_child(tmp_path: Path, pause_at: int) -> tuple[subprocess.Popen, Path]:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    out = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), str(pause_at)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        env=env,
        text=True,
    )
    return proc, out


def kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
