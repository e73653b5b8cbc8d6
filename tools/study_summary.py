"""Print the README's study tables from a report's ``results.json``.

Every number of the README section "The study, reproduced" is printed here from the run's
own record, so it can be re-made after any change: run the study, then this script::

    dmpmanifold reproduce --out report
    python tools/study_summary.py report/results.json

Prints Markdown: the paper's findings beside ours (PCA counts, kernel map vs network on small
and large sets, the plateau of the kernel count), Table I (MSAE r and its SD both in %, MAE
alpha), the ANOVA lines with their effect names and the Bonferroni-paired Table I contrasts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dmpmanifold.study.task_study import SIZE_FINDINGS
from dmpmanifold.tasks.throw.study.findings import PAPER


def pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def deg(x: float) -> str:
    return f"{x:.3g}°"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="results.json of a dmpmanifold reproduce run")
    res = json.loads(ap.parse_args().results.read_text())
    cfg, f = res["config"], res["findings"]
    print(f"run: quick={cfg['quick']}, seed {cfg['seed']}, sizes q {cfg['sizes_q']}, kernels k {cfg['kernels_k']}, "
          f"test_n {cfg['test_n']}; total {res['timings_s']['total']:.0f} s\n")

    print("| the paper's finding | paper | ours |\n|---|---|---|")
    pca = {fl: (r["pca"]["n_components_95"], r["pca"]["n_components_99"]) for fl, r in res["complexity"].items()}
    print(f"| PCA: components for > 95 % / > 99 % of the variance | {PAPER['pca']['n95']} / {PAPER['pca']['n99']} | "
          + ", ".join(f"{fl} {a} / {b}" for fl, (a, b) in pca.items()) + " |")
    for key in SIZE_FINDINGS:  # a study of one data-set size (the plateau's own line is below)
        if key in f.get("not_checked", {}):
            print(f"| {key.replace('_', ' ')} | yes | not checked: {f['not_checked'][key]} |")
    if "kernel_better_on_small_data" in f:
        small = f["kernel_better_on_small_data"]
        cells = [f"{fl} r {pct(v['kernel'][0])} vs {pct(v['dnn'][0])}, alpha {deg(v['kernel'][1])} vs {deg(v['dnn'][1])}"
                 for fl, v in small["mean_errors_r_msae_alpha_deg"].items()]
        print(f"| kernel map better than the network on small sets ({', '.join(map(str, small['sizes']))} tuples; kernel vs network) | yes | "
              f"{'yes' if small['ours'] else 'no'}: " + "; ".join(cells) + " |")
        large = f["similar_on_large_data"]
        cells = [f"{fl} r {pct(v['kernel'][0])} vs {pct(v['dnn'][0])}, alpha {deg(v['kernel'][1])} vs {deg(v['dnn'][1])}"
                 for fl, v in large["errors_r_msae_alpha_deg"].items()]
        holds = "; ".join(f"{fl}: " + ", ".join(f"{q} {'yes' if ok else 'no'}" for q, ok in by.items()) for fl, by in large["holds"].items())
        print(f"| similar on large sets ({large['size']} tuples, {large['criterion']}) | yes | {holds}: " + "; ".join(cells) + " |")
    if "attenuated_harder" in f:
        h = f["attenuated_harder"]
        print(f"| attenuated harder than ballistic ({h['size']} tuples) | yes | "
              + "; ".join(f"{m}: " + ", ".join(f"{q} {'yes' if ok else 'no'}" for q, ok in by.items()) for m, by in h["holds"].items()) + " |")
    for method in ("kernel", "dnn"):
        cells = []
        for fl, by_m in res["sizes"].items():
            by_q = by_m[method]
            cells.append(f"{fl} " + ", ".join(f"{int(q) ** 3}: {pct(by_q[q]['summary']['r_msae'])}" for q in sorted(by_q, key=int)))
        print(f"| {method}: MSAE r by training-set size | – | " + "; ".join(cells) + " |")
    pl = f.get("kernel_plateau")
    if pl is None:  # a study of one kernel count
        print(f"| kernels needed | {' / '.join(str(v) for v in PAPER['kernel_plateau_kernels'].values())} | not checked, "
              f"{f['not_checked']['kernel_plateau']} |")
    else:
        kern = "; ".join(
            f"{fl} {pl['ours'][fl]['kernels']} (" + ", ".join(f"{int(k) ** 3}: {pct(r['summary']['r_msae'])}" for k, r in sorted(res['kernels'][fl].items(), key=lambda kv: int(kv[0]))) + ")"
            for fl in pl["ours"])
        print(f"| kernels needed ({pl['criterion']}) | {' / '.join(str(v) for v in pl['paper'].values())} | {kern} |")
    for fl, conv in PAPER["converged"].items():
        if fl in res["sizes"]:
            q = max(res["sizes"][fl]["kernel"], key=int)
            k, d = res["sizes"][fl]["kernel"][q]["summary"], res["sizes"][fl]["dnn"][q]["summary"]
            print(f"| converged errors, {fl} (r MSAE / alpha MAE at {int(q) ** 3} tuples) | {pct(conv['r_msae'])} / {deg(conv['alpha_mae_deg'])} | "
                  f"kernel {pct(k['r_msae'])} / {deg(k['alpha_mae_deg'])}; network {pct(d['r_msae'])} / {deg(d['alpha_mae_deg'])} |")
    t1 = f["simulation_maps_beat_robot_map_on_radius"]
    print("| simulation maps beat the small robot set (Table I, r) | yes | "
          + ", ".join(f"{s} {'yes' if by['r'] else 'no'}" for s, by in t1["holds"].items()) + " |")

    print(f"\nTable I (robot: {res['table1']['robot']['robot_flight']}):\n")
    print("| training set (size) | ours: MSAE r % (SD, %) | ours: MAE alpha ° (SD) | paper: MSAE r % (SD as printed) | paper: MAE alpha ° (SD) |")
    print("|---|---|---|---|---|")
    for source, rec in res["table1"].items():
        s, p = rec["summary"], PAPER["table1"][source]
        print(f"| {source} ({rec['n_train']}) | {100 * s['r_msae']:.3g} ({100 * s['r_msae_sd']:.2g}) | {s['alpha_mae_deg']:.3g} ({s['alpha_mae_deg_sd']:.2g}) | "
              f"{100 * p['r_msae']:.3g} ({p['r_sd']:.2g}) | {p['alpha_mae_deg']:.3g} ({p['alpha_sd']:.2g}) |")

    st = res["statistics"]
    for key, title in (("mixed_r_se", "Mixed ANOVA, r (method x model between, size within)"),
                       ("mixed_alpha_ae_deg", "Mixed ANOVA, alpha"),
                       ("rm_r_se", "Repeated-measures ANOVA over the Table I source, r"),
                       ("rm_alpha_ae_deg", "Repeated-measures ANOVA over the Table I source, alpha")):
        rec = st.get(key, {})
        if "text" in rec:
            print(f"\n{title}:")
            for line in rec["text"]:
                print(f"- {line}")
            for pw in rec.get("pairwise", []):
                print(f"- paired {pw['A']} vs {pw['B']}: mean {pw['mean(A)']:.4g} vs {pw['mean(B)']:.4g}, "
                      f"T({pw['dof']:.0f}) = {pw['T']:.2f}, Bonferroni p = {pw['p-corr']:.2g}")


if __name__ == "__main__":
    main()
