"""Writes the "Estimator in the browser" section of BENCHMARKS.md from what
scripts/bench-browser.sh measured (bench/out/browser/)."""

import datetime
import json
import os
import re
import statistics
from pathlib import Path

env = os.environ
out = Path(env["OUT"])
SECTION = "## Estimator in the browser"
SHAPES = [(0.35, 128), (1.0, 299)]
CASES = [("patch-b1", "one patch (batch 1)"), ("batch-16", "batch of 16"), ("photo-50", "50 patches (16+16+16+2)")]


def burn_results():
    """(backend, width, px, case) -> ms, and the notes, from the BENCH lines."""
    rows, notes = {}, []
    for line in (out / "burn.log").read_text().splitlines():
        m = re.search(r"BENCH (\{.*\})", line)
        if m:
            r = json.loads(m.group(1))
            rows[(r["backend"], float(r["width"]), r["input_px"], r["case"])] = r["ms"]
        m = re.search(r"BENCH-NOTE (.*)", line)
        if m:
            notes.append(m.group(1))
    return rows, notes


def ort_results(width, px):
    name = f"ort-w{width:g}-{px}.json"
    data = json.loads((out / name).read_text())
    return {(r["threads"], r["case"]): r["ms"] for r in data["results"]}, data["ort_version"]


BURN_CASE = {"patch-b1": "patch-b1", "batch-16": "batch-b16", "photo-50": "photo-50-net"}


def fmt(ms):
    if ms is None:
        return "–"
    return f"{ms:,.0f}" if ms >= 100 else f"{ms:.1f}"


def ratio(a, b):
    return f"{a / b:.2f}" if a and b else "–"


burn, notes = burn_results()
lines = [SECTION, ""]
lines.append(
    "The scale network (MobileNetV2 of Table 5.2, one input channel, the regression head of `src/model`) in headless "
    f"Chromium ({env.get('CHROMIUM', 'chromium')}), in one run of `scripts/bench-browser.sh` on this 2-core machine "
    f"(commit {env['COMMIT']}, {datetime.date.today()}; load average {env['LOAD_BEFORE']} before, "
    f"{env['LOAD_AFTER']} after). Burn 0.22.1 runs in a wasm-bindgen-test build (`tests/wasm_bench.rs`, "
    "release profile as the app ships; wasm SIMD on: the `simd128` target feature of `.cargo/config.toml` and burn's "
    "`simd` feature), on `flex` (one thread: wasm has no threads here) with the network's own kernels "
    "(`src/model/kernels`: channels last; each inverted-residual block with an expansion as one kernel, a strip of "
    "rows at a time; 1×1 convolutions in a simd128 tile of 4 pixels × 8 channels; depthwise convolutions "
    "vectorised over channels) and on the page's "
    "WebGPU, which headless Chromium provides through SwiftShader, a CPU emulation, so WebGPU figures are a lower "
    "bound for a real GPU. ONNX Runtime Web runs the same architecture exported from PyTorch "
    "(`bench/export_onnx.py`) on its wasm backend with SIMD, on 1 and 2 threads (cross-origin isolated page). "
    "Burn runs the network folded for inference (`ScaleNet::fold_for_inference`: batch norms into the "
    "convolutions, the head's two linear dense layers into one, the same function); ONNX Runtime runs the "
    "exported graph (`bench/export_onnx.py`) with its default graph optimisations. "
    "Random weights (the time does not depend on them); inputs uniform in [−1, 1]; median of the runs after a "
    "warm-up (batch 1 on the CPU, on both sides: at least 10 runs and 3 s, so that V8 has recompiled the hot wasm "
    "functions optimised); times in ms, reading the result back included, each clock read in the page's own "
    "`performance.now()`."
)
lines.append("")
for width, px in SHAPES:
    ort, ort_version = ort_results(width, px)
    lines.append(f"### Width {width:g}, {px}² input" + (" (the demo model's shape)" if px == 128 else " (the thesis's shape)"))
    lines.append("")
    lines.append(
        f"| case | Burn CPU wasm | Burn WebGPU (SwiftShader) | ORT Web {ort_version} 1 thread | ORT Web 2 threads "
        "| Burn CPU / ORT 1 thread | Burn CPU / ORT 2 threads |"
    )
    lines.append("|---|---:|---:|---:|---:|---:|---:|")
    for case, label in CASES:
        cpu = burn.get(("cpu", width, px, BURN_CASE[case]))
        gpu = burn.get(("webgpu", width, px, BURN_CASE[case]))
        o1, o2 = ort.get((1, case)), ort.get((2, case))
        lines.append(f"| {label} | {fmt(cpu)} | {fmt(gpu)} | {fmt(o1)} | {fmt(o2)} | {ratio(cpu, o1)} | {ratio(cpu, o2)} |")
    cpu_est = burn.get(("cpu", width, px, "photo-50-estimate"))
    gpu_est = burn.get(("webgpu", width, px, "photo-50-estimate"))
    lines.append(
        f"| whole estimate of a 2400×1800 photo (50 patches sampled, cut, predicted, median) | {fmt(cpu_est)} | "
        f"{fmt(gpu_est)} | | | | |"
    )
    lines.append("")
native = [int(v) for v in (out / "native.txt").read_text().split()]
lines.append(
    f"Native `lise estimate --json --model static/models/demo.lise tests/fixtures/estimate/photo.png` (release, "
    f"flex on 2 cores; the whole command: start, model load, decode, marker search, 50 patches): median "
    f"{statistics.median(native)} ms of {len(native)}."
)
if notes:
    lines.append("")
    lines.append("Notes from the run: " + "; ".join(sorted(set(notes))) + ".")
lines.append("")
section = "\n".join(lines)
print(section)

if env.get("REPORT") == "1":
    path = Path("BENCHMARKS.md")
    text = path.read_text()
    start = text.find(SECTION)
    if start < 0:
        text = text.rstrip("\n") + "\n\n" + section
    else:
        nxt = text.find("\n## ", start + len(SECTION))
        text = text[:start] + section + ("" if nxt < 0 else text[nxt:])
    path.write_text(text)
    print("[bench] BENCHMARKS.md updated")
