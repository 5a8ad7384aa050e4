"""Write README.md of this folder from its validation JSONs and the committed ones one level up.

Compares the classified surrogate's P[unstable] after the fix (P = mean of the classifier's
P[unstable | x]) with the committed validation (P = fraction of inputs whose latent mean is
positive) and with direct MC. Every number is read from the JSON files.

    python experiments/results/paper_study_coarse/validation_classified_fix/write_readme.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
LAWS = ("coulomb", "velocity")


def _classified(path: Path) -> dict:
    data = json.loads(path.read_text())
    (v,) = [v for v in data["validations"] if v["surrogate"] == "classified"]
    return v


def _pct(p) -> str:
    return f"{100 * p:.1f}"


def _ci(ci) -> str:
    return f"[{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def _overlap(a, b) -> bool:
    return bool(a[0] <= b[1] and b[0] <= a[1])


def main() -> int:
    lines = ["# FE validation of the classified surrogate after the probability fix", "",
             "Made by `uqbrake validate` with the arguments `experiments/paper_study.py --validate-only "
             "--surrogates classified` passes (stores `runs/paper_study_coarse/stores/{law}` and `{law}_mc`, "
             "`--sizes 25,50,100,<n>`, `--n-mc 200000`, `--cluster-rtol 0.05 --coupled-span 0.05`), run directly "
             "so that the committed files one level up (which also hold the PCE) stay as they are:", "",
             "    uqbrake validate runs/paper_study_coarse/stores/coulomb "
             "--mc runs/paper_study_coarse/stores/coulomb_mc \\",
             "        --law coulomb --surrogate classified --sizes 25,50,100,140 --n-mc 200000 \\",
             "        --cluster-rtol 0.05 --coupled-span 0.05 --json <this folder>/validation_coulomb.json \\",
             "        --plot <this folder>/validation_coulomb",
             "    # velocity alike with --sizes 25,50,100,180",
             "    python experiments/results/paper_study_coarse/validation_classified_fix/write_readme.py", "",
             "The fix: the classified surrogate's P is the mean over fresh inputs of the classifier's "
             "P[unstable | x] (`ClassifiedGrowthSurrogate.probability`), its surrogate error from latent draws "
             "pushed through the link (a Jeffreys Beta rate where training had one label only); before, P was "
             "the fraction of inputs whose latent mean is positive, which is 0 for a label that stays random "
             "given the inputs (the i.i.d. roughness is not an input) and is unstable with probability below "
             "1/2 everywhere. Q2 is the per-side LOO Q2 of the growth-rate regressions (unchanged). "
             "P in %, 95 % intervals; 'overlap' = the surrogate interval meets the direct MC one.", "",
             "What this does and does not show: the label stays random given the declared inputs, so the "
             "classifier's P[unstable | x] is nearly flat and its mean is close to the training store's own "
             "occurrence; the fixed surrogate is an honest estimate (no longer 0, intervals that cover direct "
             "MC), not a better one than the direct MC of its training runs. Its Sobol indices of the "
             "indicator (`sobol.indicator`, of p(x)) describe that nearly flat p(x) and should be read with "
             "the Q2 of the growth rate beside them.", ""]
    for law in LAWS:
        new = _classified(HERE / f"validation_{law}.json")
        old_path = HERE.parent / f"validation_{law}.json"
        old = {f["family"]: f for f in _classified(old_path)["families"]}
        fams = new["families"]
        err_new = np.array([f["error"] for f in fams])
        err_old = np.array([old[f["family"]]["error"] for f in fams if f["family"] in old])
        agree_new = sum(f["agrees"] for f in fams)
        agree_old = sum(old[f["family"]]["agrees"] for f in fams if f["family"] in old)
        lines += [f"## {law}: training LHS {new['n_train']}, direct MC {new['n_mc']}", "",
                  f"* intervals overlapping direct MC: {agree_new} of {len(fams)} families "
                  f"(before the fix: {agree_old} of {len(err_old)})",
                  f"* mean |P surrogate - P MC| over the families: {100 * err_new.mean():.2f} % "
                  f"(before: {100 * err_old.mean():.2f} %), largest {100 * err_new.max():.2f} % "
                  f"(before: {100 * err_old.max():.2f} %)", "",
                  "| family | f [Hz] | Q2 | P direct MC | P classified, fixed | overlap | P classified, before | "
                  "overlap |", "|---:|---:|---:|---|---|:-:|---|:-:|"]
        for f in fams:
            o = old.get(f["family"])
            before = (f"{_pct(o['p_surrogate'])} {_ci(o['p_surrogate_ci'])}", "yes" if o["agrees"] else "no") \
                if o else ("–", "–")
            lines.append(f"| {f['family']} | {f['freq_hz_median']:.0f} | {f['q2']:.2f} | {_pct(f['p_mc'])} "
                         f"{_ci(f['p_mc_ci'])} | {_pct(f['p_surrogate'])} {_ci(f['p_surrogate_ci'])} | "
                         f"{'yes' if f['agrees'] else 'no'} | {before[0]} | {before[1]} |")
        lines.append("")
    lines += ["Convergence plots: `validation_<law>.png`/`.svg`; full tables in `validation_<law>.md`.", ""]
    (HERE / "README.md").write_text("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
