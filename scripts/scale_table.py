"""The table of docs/scale.md from scripts/scale.sh's runs.

usage: scale_table.py RUNS_DIR PERSONS...
Per run: frames, float32 data size, wall time and peak RSS (/usr/bin/time -v), the stages (train
--json), the model's size, ranks and retained energy, and `facegen info`'s peak RSS (a load).
"""
import json, pathlib, re, sys

runs = pathlib.Path(sys.argv[1])


def time_v(path):
    text = path.read_text()
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1)) * 1024
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", text).group(1)
    secs = 0.0
    for part in wall.split(":"):
        secs = secs * 60 + float(part)
    return secs, rss


print("| persons | cells | frames | data (GB, f32) | wall (s) | s per 1k frames | read | align | embed | map (thread-s) | decompose | evaluate (s) | peak RSS (GB) | RSS / data | ranks | motion energy kept (%) | mean error (mm) | model (GB) | load RSS (GB) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for n in sys.argv[2:]:
    summary = json.loads((runs / f"train{n}.json").read_text())
    wall, rss = time_v(runs / f"train{n}.time")
    _, load_rss = time_v(runs / f"info{n}.time")
    seqs = summary["sequences"]
    frames = sum(s["frames"] for s in seqs)
    data = frames * summary["vertices"] * 12
    s = summary["seconds"]
    r = summary["ranks"]
    motion = summary.get("energy", {}).get("motion", [1, 1, 1])
    energy = " / ".join(f"{100 * e:.2f}" for e in motion)
    print(f"| {n} | {len(seqs)} | {frames:,} | {data / 1e9:.2f} | {wall:.0f} | {1000 * wall / frames:.2f} "
          f"| {s.get('read_cpu', 0):.0f} | {s['align_cpu']:.0f} | {s['embed_cpu']:.0f} | {s['map_cpu']:.0f} "
          f"| {s['decompose']:.0f} | {s['evaluate']:.0f} | {rss / 1e9:.2f} | {rss / data:.2f} "
          f"| {r['style']}, {r['expression']}, {r['coefficients']} | {energy} "
          f"| {sum(q['mean_error_mm'] for q in seqs) / len(seqs):.3f} "
          f"| {summary.get('model_bytes', 0) / 1e9:.2f} | {load_rss / 1e9:.2f} |")
