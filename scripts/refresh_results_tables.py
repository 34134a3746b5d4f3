#!/usr/bin/env python3
"""Copies Tables I/II from docs/results/summary.md into docs/RESULTS.md, and the output of
scripts/check_summary.py beside them, after `mow-train summary` has regenerated summary.md.

    target/release/mow-train summary --force --results docs/results/matrix --out docs/results/summary.json \\
        --markdown docs/results/summary.md --figures docs/results/figures
    python3 scripts/refresh_results_tables.py

RESULTS.md holds the tables between the markers `<!-- BEGIN tables from docs/results/summary.md -->`
and `<!-- END tables from docs/results/summary.md -->`, and check_summary.py's output in the code
block after "On the committed data it printed:". The prose around them is not touched: numbers
quoted in it are re-read by hand.
"""
import re
import subprocess
import sys

RESULTS = "docs/RESULTS.md"
BEGIN = "<!-- BEGIN tables from docs/results/summary.md -->\n"
END = "\n<!-- END tables from docs/results/summary.md -->"


def main():
    res = open(RESULTS).read()
    md = open("docs/results/summary.md").read()
    blocks = re.findall(r"\nTable I+ in the paper's shape.*?\n\| dominated by \|[^\n]*\n", md, re.S)
    if len(blocks) != 2:
        sys.exit(f"summary.md holds {len(blocks)} tables in the paper's shape, not 2")
    tables = "\n".join(b.strip() + "\n" for b in blocks)
    if BEGIN not in res or END not in res:
        sys.exit(f"{RESULTS} has no table markers")
    check = subprocess.run([sys.executable, "scripts/check_summary.py"], capture_output=True, text=True)
    if check.returncode != 0:
        sys.exit("check_summary.py found mismatches:\n" + check.stdout)
    res = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda m: BEGIN + tables + END, res,
                 count=1, flags=re.S)
    res = re.sub(r"(On the committed data it printed:\n\n```\n).*?(\n```)",
                 lambda m: m.group(1) + check.stdout.strip() + m.group(2), res, count=1, flags=re.S)
    open(RESULTS, "w").write(res)
    print(f"{RESULTS}: Tables I/II and check_summary.py's output refreshed")


if __name__ == "__main__":
    main()
