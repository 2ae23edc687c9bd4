"""A very stiff pedestal gives the rigid result through the FMUs (issue 20, mounts).

    python benchmarks/mount_fmu_stiff_limit.py [--periods 8]

Runs examples/double_reduction/helical_mounted.toml through its FMUs (its SSP, the
Newton coupling) with both mounts' stiffness set to k = 1e10, 1e11, 1e12 N/m in x
and y (masses and dashpots as in the file), and the same file with its mounts
removed (every bearing on rigid ground), and prints the largest deviation of the
journals (relative to their pedestals) from the rigid run, in units of the smallest
clearance C = 60 um, with the ratio between successive k: a compliance 1/k in
series with the bearings makes it fall as 1/k. Each file is built once into
$COSIM_CACHE/systems (docs/guide/mounts.md quotes the figures).
"""

from __future__ import annotations

import argparse
import csv
import re
import tempfile
from pathlib import Path

import numpy as np

from cosim.system_cosim import simulate_system_ssp, system_ssp_path

MOUNTED = Path(__file__).resolve().parents[1] / "examples/double_reduction/helical_mounted.toml"
C_MIN = 60e-6


def _journals(out: Path) -> tuple[list[str], np.ndarray]:
    with open(out / "results.csv", newline="") as f:
        reader = csv.reader(f)
        head = next(reader)
        rows = np.array([[float(v) for v in row] for row in reader])
    cols = [j for j, n in enumerate(head) if re.fullmatch(r"(in|mid|out)_[ab]_[xy]", n)]
    return [head[j] for j in cols], rows[:, cols]


def variants(text: str) -> dict[str, str]:
    """The rigid file and the file at each pedestal stiffness (name → text)."""
    rigid = re.sub(r'\nmount = "\w+"', "", text)
    rigid = rigid[: rigid.index("[[mounts]]")] + rigid[rigid.index("[drive]") :]
    name = 'name = "double_reduction_helical_mounted"'
    out = {"rigid": rigid.replace(name, 'name = "double_reduction_helical_rigid"')}
    for k in (1e10, 1e11, 1e12):
        body = re.sub(r"stiffness = \[[0-9.e+]+, [0-9.e+]+\]( +#[^\n]*)?\n",
                      f"stiffness = [{k:.1e}, {k:.1e}]\n", text)  # fmt: skip
        tag = f"k1e{round(np.log10(k))}"
        out[f"{k:.0e}"] = body.replace(name, f'name = "double_reduction_helical_{tag}"')
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--periods", type=int, default=8)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs = {}
        for name, text in variants(MOUNTED.read_text()).items():
            path = tmp / f"{name}.toml"
            path.write_text(text)
            simulate_system_ssp(system_ssp_path(path), tmp / name, periods=args.periods)
            runs[name] = _journals(tmp / name)
    head, rigid = runs.pop("rigid")
    print(f"{args.periods} periods of the fastest mesh; deviation from the rigid run / C")
    previous = None
    for name, (h, rows) in runs.items():
        assert h == head
        dev = float(np.max(np.abs(rows - rigid))) / C_MIN
        ratio = f"  ratio {previous / dev:.2f}" if previous else ""
        print(f"k = {name} N/m: {dev:.3e}{ratio}")
        previous = dev


if __name__ == "__main__":
    main()
