"""Which two-link controller wins when each is tuned by the same procedure and the same
effort budget?  (The thesis compares them at hand-tuned gains of different strength.)

For each controller in ``which_wins.toml`` this writes a tune file (``[common]`` plus the
controller's gains), runs ``neuroadapt tune`` on it, and collects the results of the
summaries into one Markdown table, ``DIR/which_wins.md``::

    python examples/tune/which_wins.py --out which-wins [--trials N] [--only pid,mlnn]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import tomli_w

HERE = Path(__file__).resolve().parent


def tune_file(common: dict, kind: str, own: dict) -> dict:
    return {"controller": kind, **({"variant": own["variant"]} if "variant" in own else {}),
            "base": common["base"], "gain": own["gain"], "objective": common["objective"],
            "constraints": common["constraints"], "monte_carlo": common["monte_carlo"],
            "study": {**common["study"], "name": f"which-wins-{kind}"}}


def row(kind: str, s: dict) -> list[str]:
    a, b = s["after"], s["before"]
    n, h = a["nominal"], a["holdout"]

    def f(v):
        return f"{v:.4g}"

    start = f(b["objective"]) if b["reason"] is None else "infeasible"
    return [kind, start, f(s["best_value"]), f(n["ise"]), f(n["itae"]), f(n["rms_tau"]), f(n["max_tau"]),
            f"{f(h['ise']['mean'])} ± {f(h['ise']['std'])}", f(h["ise"]["q90"]),
            f"{h['diverged']} / {h['violated']}",
            ", ".join(f"{k.split('.', 1)[1]} = {v:.3g}" for k, v in s["best_params"].items())]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("which-wins"))
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--only", default=None, help="Comma-separated controller kinds.")
    args = ap.parse_args()
    spec = tomllib.loads((HERE / "which_wins.toml").read_text())
    kinds = list(spec["controllers"]) if args.only is None else args.only.split(",")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for kind in kinds:
        path = args.out / f"{kind}.toml"
        path.write_text(tomli_w.dumps(tune_file(spec["common"], kind, spec["controllers"][kind])))
        cmd = [sys.executable, "-c", "from neuroadapt.faces.cli import main; main()", "tune", str(path),
               "--out", str(args.out / kind)]
        if args.trials is not None:
            cmd += ["--trials", str(args.trials)]
        subprocess.run(cmd, check=True)
        rows.append(row(kind, json.loads((args.out / kind / "summary.json").read_text())))
    header = ["controller", "objective at start", "objective tuned", "ISE", "ITAE", "RMS τ", "max |τ|",
              "held-out ISE (mean ± std)", "held-out ISE q90", "held-out diverged / broke budget",
              "tuned gains"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in sorted(rows, key=lambda r: float(r[2]))]
    table = "\n".join(lines) + "\n"
    (args.out / "which_wins.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
