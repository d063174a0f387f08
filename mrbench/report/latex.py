"""tables.tex: the paper's six tables as booktabs floats that drop into a paper.

One short caption each (LaTeX adds "Table N:" itself); the cell format and the paired tests
are explained once, in a note under the first table; each table's own facts (cells measured,
clamped labeled counts, capped pools) in a small note under it. A table wider than the text
is scaled to it (`\\mrbenchfit`, graphicx), as booktabs users do, so nothing is overfull.
Needs `\\usepackage{booktabs,graphicx}`.
"""
from __future__ import annotations

import pandas as pd

from mrbench.report.compare import BETTER
from mrbench.report.paper import AXIS_LABELS, Layout
from mrbench.report.tables import Meta, _blocks, _col_label, _row_label, _signed, _status, legend

# Scale a box to the line width only when it is wider (small tables keep their type size).
FIT_MACRO = [
    "\\ifdefined\\mrbenchbox\\else\\newsavebox{\\mrbenchbox}\\fi",
    "\\providecommand{\\mrbenchfit}[1]{\\sbox{\\mrbenchbox}{#1}%",
    "  \\ifdim\\wd\\mrbenchbox>\\linewidth\\resizebox{\\linewidth}{!}{\\usebox{\\mrbenchbox}}%",
    "  \\else\\usebox{\\mrbenchbox}\\fi}",
]


def tex(s: str) -> str:
    """Escape text for LaTeX (the characters the report's labels and notes use)."""
    return (s.replace("\\", "\\textbackslash{}").replace("_", "\\_").replace("%", "\\%").replace("&", "\\&")
            .replace("#", "\\#").replace("Δ", "$\\Delta$").replace("±", "$\\pm$").replace("—", "---")
            .replace("†", "$\\dagger$").replace("<", "$<$").replace(">", "$>$").replace("−", "-")
            .replace("≥", "$\\geq$"))


def _measured(c: pd.Series, show_n: bool) -> str:
    if c["n"] == 0 or pd.isna(c["mean"]):
        return "---"
    std = f"$\\pm${c['std']:.1f}" if pd.notna(c["std"]) else ""
    mark = c.get("mark", "") or ""
    mark = ("$^{*}$" if mark == BETTER else "$^{\\dagger}$") if mark else ""
    n = f" ({c['n']})" if show_n else ""
    return f"{c['mean']:.1f}{std}{n}{mark}"


def data_short(meta: Meta) -> str:
    if meta.source == "simulated":
        return "simulated data (not the paper's recordings)"
    return "the MREO recordings" if meta.source == "mreo" else f"data {meta.source}"


def method_note(cells: pd.DataFrame) -> str:
    """What every cell means and how the marks are tested: written once, under table 1."""
    return ("Cells: mean accuracy (\\%) $\\pm$ std over folds (folds in parentheses where they differ within a "
            "table); the row \\textit{paper}: the paper's value; $\\Delta$ = measured $-$ paper; "
            "--- = no finished run. "
            + tex(legend(pd.DataFrame())).replace("$\\dagger$", "$^{\\dagger}$").replace("Marks: *", "Marks: $^{*}$"))


def caption(layout: Layout, meta: Meta) -> str:
    title = layout.title().split(": ", 1)[1]
    return tex(f"{title}; {data_short(meta)}, profile {meta.profile}, commit {meta.commit_text}.")


def table_latex(cells: pd.DataFrame, layout: Layout, meta: Meta, notes: list[str], first: bool) -> str:
    blocks = list(_blocks(cells, layout.table))
    width = max(len(cols) for _, cols, _ in blocks)
    t = cells[(cells["table"] == layout.table) & (cells["n"] > 0)]
    ns = sorted(set(t["n"]))
    show_n = len(ns) > 1
    note = [f"{_status(cells, layout.table)}" + (f"; {ns[0]} folds per cell" if len(ns) == 1 else "") + "."]
    note += notes
    out = ["\\begin{table}[tbp]", "\\centering", "\\small", "\\setlength{\\tabcolsep}{3pt}",
           f"\\caption{{{caption(layout, meta)}}}", f"\\label{{tab:mrbench-{layout.table}}}",
           "\\mrbenchfit{\\begin{tabular}{ll" + "r" * width + "}", "\\toprule"]
    for b_i, (axis, cols, rows) in enumerate(blocks):
        if b_i:
            out.append("\\midrule")
        out.append(f" & & \\multicolumn{{{len(cols)}}}{{c}}{{{tex(AXIS_LABELS.get(axis, axis))}}} \\\\")
        out.append(f"\\cmidrule(lr){{3-{2 + len(cols)}}}")
        out.append("Model & Modality set & " + " & ".join(tex(_col_label(axis, v)) for v in cols) + " \\\\")
        out.append("\\midrule")
        for r_i, r in enumerate(rows):
            r = r.sort_values("col")
            first_cell = r.iloc[0]
            m, mod = _row_label(first_cell["model"], first_cell["protocol"], first_cell["modality"],
                                first_cell["paper_row"])
            meas = [_measured(c, show_n) for _, c in r.iterrows()]
            pap = ["" if pd.isna(c["paper"]) else f"{c['paper']:.1f}" for _, c in r.iterrows()]
            dif = ["" if pd.isna(c["difference"]) else f"${_signed(c['difference'])}$" for _, c in r.iterrows()]
            if r_i:
                out.append("\\addlinespace")
            out.append(f"{tex(m)} & {tex(mod)} & " + " & ".join(meas) + " \\\\")
            if any(pap):
                out.append(" & \\emph{paper} & " + " & ".join(pap) + " \\\\")
                out.append(" & $\\Delta$ & " + " & ".join(dif) + " \\\\")
    out += ["\\bottomrule", "\\end{tabular}}"]
    text = " ".join(tex(n) for n in note)
    if first:
        text += " " + method_note(cells)
    else:
        text += " Cells and marks as in Table~\\ref{tab:mrbench-1}."
    out += ["\\par\\smallskip", f"{{\\footnotesize\\raggedright {text}\\par}}", "\\end{table}", ""]
    return "\n".join(out)


def document_latex(cells, layouts, meta: Meta, notes: dict[int, list[str]] | None = None) -> str:
    head = ["% mrbench report: the paper's tables 1-6. Needs \\usepackage{booktabs,graphicx}.",
            f"% Data: {meta.data_text}.",
            f"% Store {meta.uri}, experiment {meta.experiment}; compiled {meta.generated}.",
            *FIT_MACRO, ""]
    order = sorted(layouts)
    return "\n".join(head + [table_latex(cells, layouts[t], meta, (notes or {}).get(t, []), t == order[0])
                             for t in order])
