import json, sys
from pathlib import Path
a, b = Path(sys.argv[1]), Path(sys.argv[2])
skip = ("seconds",)
bad = 0
for run in sorted(p.name for p in a.iterdir()):
    ra = [json.loads(l) for l in (a / run / "metrics.jsonl").read_text().splitlines()]
    fb = b / run / "metrics.jsonl"
    if not fb.is_file(): print(run, "MISSING"); bad += 1; continue
    rb = [json.loads(l) for l in fb.read_text().splitlines()]
    diffs = []
    for x, y in zip(ra, rb):
        for k in x:
            if any(s in k for s in skip): continue
            if x.get(k) != y.get(k): diffs.append((x["step"], k, x.get(k), y.get(k)))
    print(run, "rows", len(ra), len(rb), "identical" if not diffs and len(ra) == len(rb) else f"DIFF {diffs[:4]}")
    bad += bool(diffs) or len(ra) != len(rb)
sys.exit(bad)
