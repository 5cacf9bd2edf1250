#!/usr/bin/env python3
"""The hostile-input catalogue: records written by the Rust CLI cases (tests/common/mod.rs,
`ORGMESH_CATALOGUE=DIR cargo test --release`) → the table in docs/RELIABILITY.md.

    catalogue.py DIR --check docs/RELIABILITY.md   # CI: counts, memory bound, doc in step
    catalogue.py DIR --write-doc docs/RELIABILITY.md

--check fails when fewer than MIN_CASES cases ran, when a case's peak memory is over the
bound without being listed as genuinely big, or when the doc's table names a case that no
longer exists or lacks one that does (peak memory and times in the doc are from the run that
wrote it; they are not compared).
"""
import json
import pathlib
import re
import sys

MIN_CASES = 60
PEAK_MB = 256.0
START, END = "<!-- catalogue:start -->", "<!-- catalogue:end -->"


def load(d):
    recs = []
    for p in sorted(pathlib.Path(d).glob("*.json")):
        recs.append(json.loads(p.read_text()))
    return sorted(recs, key=lambda r: r["name"])


def cell(s):
    s = s.replace("|", "\\|").replace("\n", " ")
    return s if len(s) <= 160 else s[:157] + "…"


def table(recs):
    lines = [
        f"{len(recs)} cases. Exit codes: 0 success (warnings go to stderr and the report), 1 input or option error, "
        "2 an input file that cannot be read, 3 not a valid solid (`check`). Peak = the child's maximum resident set "
        "(`wait4`), on the machine that wrote this table.",
        "",
        "| case | command | exit | message (first error/warning line) | peak MB | s |",
        "|---|---|---|---|---|---|",
    ]
    for r in recs:
        lines.append(
            f"| `{r['name']}` | `{cell(r['command'])}` | {r['code']} | {cell(r['message'])} | {r['peak_mb']:.1f} | {r['seconds']:.2f} |"
        )
    return "\n".join(lines)


def doc_names(text):
    if START not in text or END not in text:
        return None
    body = text.split(START, 1)[1].split(END, 1)[0]
    return set(re.findall(r"^\| `([^`]+)` \|", body, flags=re.M))


def main():
    if len(sys.argv) != 4 or sys.argv[2] not in ("--check", "--write-doc"):
        print(__doc__)
        return 2
    recs = load(sys.argv[1])
    doc = pathlib.Path(sys.argv[3])
    if sys.argv[2] == "--write-doc":
        text = doc.read_text() if doc.exists() else "# Reliability\n"
        block = f"{START}\n{table(recs)}\n{END}"
        if START in text and END in text:
            pre, rest = text.split(START, 1)
            text = pre + block + rest.split(END, 1)[1]
        else:
            text = text.rstrip("\n") + "\n\n## Hostile-input catalogue\n\n" + block + "\n"
        doc.write_text(text)
        print(f"wrote {len(recs)} cases into {doc}")
        return 0
    passed = failed = 0

    def verdict(ok, what):
        nonlocal passed, failed
        if ok:
            passed += 1
            print(f"PASS {what}")
        else:
            failed += 1
            print(f"FAIL {what}")

    verdict(len(recs) >= MIN_CASES, f"{len(recs)} catalogue cases ran (at least {MIN_CASES})")
    for r in recs:
        verdict(r["peak_mb"] <= PEAK_MB or r["name"].startswith("big-"), f"{r['name']}: peak {r['peak_mb']} MB")
        verdict(r["code"] is not None, f"{r['name']}: exited (code {r['code']})")
    names = doc_names(doc.read_text()) if doc.exists() else None
    if names is None:
        verdict(False, f"{doc} has no catalogue section (run with --write-doc)")
    else:
        ran = {r["name"] for r in recs}
        verdict(not (names - ran), f"doc lists no stale cases {sorted(names - ran)}")
        verdict(not (ran - names), f"doc lists every case {sorted(ran - names)}")
    print(f"catalogue: {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
