"""Write README.md of this folder from summary.json, validation_kl_coulomb.json and fit_kl_coulomb_*.json.

The i.i.d.-roughness comparison is read from ``../paper_study_coarse/validation_coulomb.json`` (the paper
study's validation on the same model).
Usage: ``python experiments/results/kl_roughness_coarse/write_readme.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
IID = HERE.parent / "paper_study_coarse" / "validation_coulomb.json"  # PCE and classified rows of the i.i.d. study
IID_PCE = IID
MIN_Q2 = 0.5  # the report's usability bar (uqbrake.analysis.family_pce.MIN_USABLE_Q2)


def pct(p) -> str:
    return f"{100 * p:.1f} %"


def ci(c) -> str:
    return f"[{100 * c[0]:.1f}, {100 * c[1]:.1f}]"


def _validation_rows(val: dict) -> tuple[list[str], dict]:
    rows, by_kind = [], {}
    for v in val["validations"]:
        for f in v["families"]:
            if f.get("p_surrogate") is None:
                continue
            overlap = not (f["p_surrogate_ci"][1] < f["p_mc_ci"][0] or f["p_mc_ci"][1] < f["p_surrogate_ci"][0])
            by_kind.setdefault(v["surrogate"], []).append((f, overlap))
            rows.append(f"| {v['surrogate']} | {f['family']} | {f['freq_hz_median']:.0f} | "
                        f"{f['n_present_train']}/{v['n_train']} / {f['n_present_mc']}/{v['n_mc']} | {f['q2']:.3f} "
                        f"({f['q2_method']}) | {pct(f['p_surrogate'])} {ci(f['p_surrogate_ci'])} | "
                        f"{pct(f['p_mc'])} {ci(f['p_mc_ci'])} | {100 * abs(f['error']):.1f} | "
                        f"{'yes' if overlap else 'no'} |")
    return rows, by_kind


def _top(d: dict, k: int = 3) -> str:
    items = sorted(((v, n) for n, v in d.items() if v == v), reverse=True)[:k]
    return ", ".join(f"{n} {v:.2f}" for v, n in items)


def main() -> None:
    summ = json.loads((HERE / "summary.json").read_text())
    val = json.loads((HERE / "validation_kl_coulomb.json").read_text())
    fits = {k: json.loads((HERE / f"fit_kl_coulomb_{k}.json").read_text())
            for k in ("pce", "classified") if (HERE / f"fit_kl_coulomb_{k}.json").is_file()}
    t = summ["timings_s"]
    workers = summ.get("workers", 2)  # a summary without "workers" comes from a run with 2
    n_in = 4 + 2 * summ["kl_terms_per_pad"]
    energy = summ["kl_energy_fraction_per_pad"]
    energy_s = f"{energy[0]:.3f}" if isinstance(energy, list) else str(energy)
    L = [
        "# The paper's Coulomb study with correlated (KL) lining roughness, surrogates validated by direct MC",
        "",
        "Made by `experiments/kl_roughness_study.py`:",
        "",
        f"    python experiments/kl_roughness_study.py --level {summ['level']} --n {summ['n_train']} "
        f"--mc {summ['n_mc']} --workers {workers} \\",
        f"        --out {summ.get('out', 'runs/kl_study_coarse')} --results experiments/results/kl_roughness_coarse",
        "",
        "The paper's Coulomb inputs (`uqbrake/data/studies/paper_coulomb.toml`: 1 MPa, 10 km/h, mu_c, E_x, E_z, "
        "G_xz) on "
        f"the {summ['level']} FE brake (nominal basis), with the i.i.d. lining roughness replaced by a translated "
        "Gaussian field per pad: the same Beta(35.79, 15.39) marginal on 0-360 um at every node, squared-exponential "
        f"correlation of length {1e3 * summ['corr_length_m']:.0f} mm on the lining surface, {summ['kl_terms_per_pad']} "
        f"KL latents per pad (standard normal; the truncated field keeps {energy_s} of the field's variance and is "
        f"rescaled to unit variance per node). Every random input is now a surrogate input: d = {n_in} "
        f"(4 declared + {2 * summ['kl_terms_per_pad']} roughness latents, `rough_1..rough_"
        f"{2 * summ['kl_terms_per_pad']}`, one Sobol group `roughness`).",
        "",
        f"* Training: optimised LHS of {summ['n_train']} ({summ.get('kl_coulomb', {}).get('failed', '?')} failed), "
        f"{t.get('run kl_coulomb', float('nan')) / 60:.1f} min with {workers} worker{'s' if workers != 1 else ''} "
        "on the shared machine; direct MC: "
        f"{summ['n_mc']} plain Monte Carlo realisations of the same inputs, another seed "
        f"({summ.get('kl_coulomb_mc', {}).get('failed', '?')} failed), "
        f"{t.get('run kl_coulomb_mc', float('nan')) / 60:.1f} min.",
        "* `validation_kl_coulomb.{json,md,png,svg}`: `uqbrake validate` (joint tracking of both stores; every "
        "family unstable in some realisation of either store; Q2 by leave-one-out; P from 200,000 surrogate "
        "samples with sampling + surrogate-error interval against the Clopper-Pearson interval of direct MC; "
        "|dP| for surrogates fitted on the first 25, 50, 100, 120 training runs).",
        "* `fit_kl_coulomb_{pce,classified}.json`: `uqbrake fit` on the training store alone (its own tracking, "
        "so family numbers differ from the validation's): Sobol indices of the growth rate and of the "
        "instability indicator with the roughness group.",
        "",
        "## Surrogate P against direct Monte Carlo",
        "",
        "| surrogate | family | f [Hz] | present (train / MC) | Q2 | P surrogate [%] (95 %) | P MC [%] (95 %) | "
        "\\|dP\\| [points] | intervals overlap |",
        "|:--|---:|---:|:--|:--|:--|:--|---:|:-:|",
    ]
    rows, by_kind = _validation_rows(val)
    L += rows
    L.append("")
    lead = max((f for v in val["validations"] for f in v["families"] if f.get("p_mc") is not None),
               key=lambda f: f["p_mc"])
    kinds = {}
    for kind, fs in by_kind.items():
        fl = [f for f, _ in fs if f["family"] == lead["family"]]
        if fl:
            kinds[kind] = fl[0]
    L.append(f"The most frequently unstable family, {lead['family']} at {lead['freq_hz_median']:.0f} Hz, "
             f"is unstable in {pct(lead['p_mc'])} {ci(lead['p_mc_ci'])} of the direct-MC realisations. "
             + "; ".join(f"{k}: {pct(f['p_surrogate'])} (Q2 {f['q2']:.2f}, |dP| {100 * abs(f['error']):.1f} points)"
                         for k, f in kinds.items()) + ".")
    if IID.is_file():
        iid = json.loads(IID.read_text())
        fams = [f for v in iid["validations"] for f in v["families"] if f.get("p_mc") is not None]
        top = max(fams, key=lambda f: f["p_mc"])
        pce = json.loads(IID_PCE.read_text()) if IID_PCE.is_file() else {"validations": []}
        q2_pce = [f["q2"] for v in pce["validations"] if v["surrogate"] == "pce" for f in v["families"]
                  if f.get("q2") is not None and f.get("n_present_train", 0) >= 100]
        L += ["", "With the paper's i.i.d. roughness (`../paper_study_coarse/validation_coulomb.json`, "
              "140 LHS + 500 MC) "
              f"the most frequent family there, {top['family']} at {top['freq_hz_median']:.0f} Hz, is unstable in "
              f"{pct(top['p_mc'])} {ci(top['p_mc_ci'])} by direct MC" +
              (f", and the declared inputs explain almost none of any growth rate (PCE Q2 at most "
               f"{max(q2_pce):.2f} over the families present in >= 100 training runs)"
               if q2_pce else "") + ". A correlated roughness of the same marginal makes the top family's instability "
              f"{'more' if lead['p_mc'] > top['p_mc'] else 'less'} frequent ({pct(lead['p_mc'])} against "
              f"{pct(top['p_mc'])})"
              + (f", and, the roughness being a surrogate input now, the best growth-rate Q2 of that family is "
                 f"{max(f['q2'] for f in kinds.values()):.2f}" if kinds else "") + "."]
    L += ["", "## Sobol indices (training store, families with Q2 >= 0.5)", ""]
    for kind, fit in fits.items():
        for f in fit["families"]:
            q2 = f.get("q2_loo")
            if q2 is None or q2 < MIN_Q2 or f.get("p_unstable", 0) < 0.05:
                continue
            s = f["sobol"]
            g = s.get("groups", {}).get("roughness", {})
            line = (f"* {kind}, family {f['family']} (P direct {pct(f['p_unstable'])}, surrogate "
                    f"{pct(f['p_unstable_surrogate'])}, Q2 {q2:.2f}): growth rate ST {_top(s['ST'])}; roughness "
                    f"group S1 {g.get('S1', float('nan')):.2f}, ST {g.get('ST', float('nan')):.2f}")
            ind = s.get("indicator")
            if ind and "ST" in ind:
                gi = ind.get("groups", {}).get("roughness", {})
                line += (f". Indicator ({ind['of'].split(':')[0]}): ST {_top(ind['ST'])}; roughness group ST "
                         f"{gi.get('ST', float('nan')):.2f}")
            L.append(line + ".")
    reg = {k: 100 * abs(f["error"]) for k, f in kinds.items() if k != "classified"}
    cl = kinds.get("classified")
    missed = [k for k, f in kinds.items() if k != "classified" and not f["agrees"]]
    L += ["", "## Reading", "",
          "* " + (f"The classifier-based surrogate (`classified`: GP classifier of the CEA's flag, P = mean of "
                  f"P[unstable | x]) is within {100 * abs(cl['error']):.1f} points of direct MC on the leading family"
                  if cl else "No classified validation")
          + (f"; the growth-rate regressions are {', '.join(f'{k} {e:.1f}' for k, e in reg.items())} points off"
             + (f" and their intervals miss direct MC ({', '.join(missed)}): they put the sign of the growth rate "
                "wrong in a part of the input space where it is small (the square-root kink at onset, contact-state "
                "jumps of the roughness), and their intervals only carry their own regression error"
                if missed else ", their intervals meeting direct MC")
             + "." if reg else "."),
          "* Only Coulomb friction was run (machine time: the two stores took "
          f"{(t.get('run kl_coulomb', 0) + t.get('run kl_coulomb_mc', 0)) / 60:.0f} min); the velocity law and "
          "the default mesh remain to be done.", ""]
    (HERE / "README.md").write_text("\n".join(L))
    print(f"wrote {HERE / 'README.md'}")


if __name__ == "__main__":
    main()
