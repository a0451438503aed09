"""Writes the section "## All cores for a photo in the browser" of
BENCHMARKS.md from what scripts/bench-pool.sh measured (bench/out/pool/)."""

import datetime
import json
import os
import re
from pathlib import Path

env = os.environ
out = Path(env["OUT"])
SECTION = "## All cores for a photo in the browser"
BEFORE = "## The GPU paths natively"
SHAPES = [(0.35, 128, "demo.lise", "the demo model's shape: the bundled model"),
          (1.0, 299, "untrained-w1-299.lise", "the thesis's shape: untrained weights")]

lise = json.loads((out / "lise.json").read_text())


def fmt(ms):
    return "–" if ms is None else (f"{ms:,.0f}" if ms >= 100 else f"{ms:.1f}")


lines = [SECTION, ""]
lines.append(
    f"One run of `scripts/bench-pool.sh` (commit {env['COMMIT']}, {datetime.date.today()}, "
    f"{env.get('CHROMIUM', 'chromium')}, headless, on this machine: {lise['cpus']} cores, {lise['cpu_model']}; "
    f"load average {env['LOAD_BEFORE']} before, {env['LOAD_AFTER']} after). LISE: the app's release build "
    "(`trunk build --release`), its analysis worker driven through its own messages by `bench/pool_bench.mjs`: "
    f"a 2400 × 1800 photo without a marker (`lise synth`, {lise['photo']}), the model started on the CPU, "
    "then the whole estimate of 50 patches (sampled, cut, read by the network, their median) on one worker "
    "(`workers=1`) and with one helper worker (`workers=2`; by default the app starts one per core beyond the "
    "first two: `src/app/worker/helpers.rs`, `src/inference/spread.rs`); median of 10 estimates after 2 untimed ones. ONNX Runtime Web: the network "
    "alone on the same 50 inputs (16 + 16 + 16 + 2, `bench/ort_web_bench.mjs`, cross-origin isolated page), on "
    "1 and 2 threads, in the same run. The LISE figures include the sampling, cutting and median that ONNX "
    "Runtime's do not."
)
lines.append("")
for width, px, model, what in SHAPES:
    ort = json.loads((out / f"ort-w{width:g}-{px}.json").read_text())
    ort_ms = {r["threads"]: r["ms"] for r in ort["results"] if r["case"] == "photo-50"}
    runs = {r["workers_asked"]: r for r in lise["results"] if r["model"] == model}
    one, pool = runs[1], runs[max(runs)]
    best_threads = min(ort_ms, key=ort_ms.get)
    best = ort_ms[best_threads]
    lines.append(f"### Width {width:g}, {px}² input ({what})")
    lines.append("")
    lines.append(f"| | LISE, 1 worker | LISE, {pool['workers']} workers | ORT Web {ort['ort_version']}, 1 thread "
                 f"| ORT Web, 2 threads | LISE {pool['workers']} workers / ORT at its best ({best_threads} thread"
                 f"{'s' if best_threads > 1 else ''}) |")
    lines.append("|---|---:|---:|---:|---:|---:|")
    lines.append(f"| 50-patch photo, ms (LISE: the worker's clock) | {fmt(one['worker_ms'])} | {fmt(pool['worker_ms'])} "
                 f"| {fmt(ort_ms.get(1))} | {fmt(ort_ms.get(2))} | **{pool['worker_ms'] / best:.2f}** |")
    lines.append(f"| the same, from the page's message to the answer | {fmt(one['wall_ms'])} | {fmt(pool['wall_ms'])} "
                 f"| | | {pool['wall_ms'] / best:.2f} |")
    lines.append("")
    same = len({v for r in runs.values() for v in r["px_per_mm"]}) == 1
    helpers = "; ".join(pool.get("helper_logs", [])) or "no helper line seen"
    lines.append(f"Speed-up of the helpers: {one['worker_ms'] / pool['worker_ms']:.2f}×. "
                 f"The same estimate on every run and worker count: {'yes' if same else 'NO'} "
                 f"({one['px_per_mm'][0]:.6g} px/mm). Helpers: {helpers}.")
    lines.append("")
lines.append(
    "How: the analysis worker starts its helpers with the model (when a photo is shown), each a dedicated worker "
    "of the same script and module with its own copy of the model on the CPU; it sends each the photo's grayscale "
    "levels once per photo, then, per batch of 8 patches, only where to cut them (a few numbers a patch); each "
    "helper cuts and reads its batches and answers with their scales, two batches queued at a time, while the "
    "analysis worker reads batches of its own (`src/inference/spread.rs`). Every count of workers reads the same "
    "patches in the same batches, so the estimate is the same to the last bit (checked above and by the e2e test "
    "`an estimate reads its patches on every core…`). A helper holds its copy of the model and the photo: the "
    "memory figures above are each helper's wasm memory after its warm-up, before a photo (a 20 MP photo adds "
    "20 MB to each). Workers rather than wasm threads: threads need a nightly std built with atomics and a "
    "cross-origin isolated page (COOP/COEP headers), which a plain static host and the offline copy do not give, "
    "and a panic in one thread would take the others down; workers need neither, and a helper that fails only "
    "loses its batch, which the analysis worker then reads itself. `?workers=N` in the app's address sets the "
    "count (1: the analysis worker alone); WebGPU, when chosen, runs without helpers."
)
lines.append("")
lines.append("Reproduce: `scripts/bench-pool.sh` (or `DIST=path/to/built/app scripts/bench-pool.sh`).")
lines.append("")
section = "\n".join(lines)
print(section)

if env.get("REPORT", "1") == "1":
    path = Path("BENCHMARKS.md")
    text = path.read_text()
    pattern = re.compile(rf"^{re.escape(SECTION)}\n.*?(?=^## )", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: section + "\n", text)
    elif BEFORE in text:
        text = text.replace(BEFORE, section + "\n" + BEFORE, 1)
    else:
        text = text.rstrip("\n") + "\n\n" + section
    path.write_text(text)
