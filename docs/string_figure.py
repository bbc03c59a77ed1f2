"""Regenerate the README's figure of speed along the string: `python docs/string_figure.py`.

Eight followers in the analytic world behind the `platoon` scenario's lead, 30 + 2·sin(2πt/10)
m/s (here from t = 0), each starting at 30 m/s and 60 m behind its predecessor, v_d = 30 m/s,
τ = 1.8 s, for 100 s: PIDB K2 and IDM side by side, drawn by `bas-acc plot`'s own code
(`bas_acc.analysis.plot_logs`) from the logs read back. Prints each run's string gains and
least h per vehicle, from `inspect`'s summary of the same logs.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from bas_acc.analysis import plot_logs, summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import read_log

LEAD = "sinusoid(mean=30, amp=2, period=10)"  # the platoon scenario's lead_sine
RUNS = [
    ("pidb-k2", dict(controller="pidb", gains="K2")),
    ("idm", dict(controller="idm")),
]
OUT = Path(__file__).parent / "platoon-string.png"


def main(out: Path = OUT) -> None:
    """Run the platoons and write the figure to ``out``."""
    with tempfile.TemporaryDirectory() as tmp:
        logs = []
        for name, opts in RUNS:
            cfg = resolve_run_config(
                world="analytic", platoon=8, lead=LEAD, initial=(30.0, 30.0, 60.0),
                v_desired=30.0, tau_d=1.8, duration=100.0, **opts,
            )  # fmt: skip
            log = read_log(run(cfg, out=Path(tmp) / f"{name}.mcap").path)
            s = summarize(log)
            st = s["string"]
            min_h = ", ".join(f"{v}={x['min_h_m']:.2f}" for v, x in s["vehicles"].items())
            print(
                f"{name}: amplification_peak={st['amplification_peak']:.3f} "
                f"amplification_l2={st['amplification_l2']:.3f} stable={st['stable']} "
                f"collisions={s['collisions']} min h [m]: {min_h}"
            )
            logs.append(log)
        plot_logs(logs, out)
    print(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
