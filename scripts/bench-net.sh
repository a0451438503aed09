#!/usr/bin/env bash
# The scale network (MobileNetV2 of Table 5.2) in Burn's flex CPU backend
# against the same network in PyTorch on the CPU, on this machine in one run:
# builds examples/net_bench.rs, runs it, then bench/net_bench.py (one after the
# other), and writes the section "## Network vs PyTorch (CPU)" of BENCHMARKS.md
# (other sections are kept). Raw JSON lines go to bench/out/net/.
#
#   scripts/bench-net.sh                 # the full run, two rounds (~8 min on 2 cores)
#   scripts/bench-net.sh --quick         # a smoke test, fewer runs per case, one round
#   scripts/bench-net.sh --rounds 3      # rounds of both programs, alternating (default 2)
#   scripts/bench-net.sh --layers        # also each layer of a 128² batch-32 training step
#   scripts/bench-net.sh --cases infer-299-b1,train-128-b32
#   scripts/bench-net.sh --no-report     # print, do not touch BENCHMARKS.md
#
# Both run on 2 threads: RAYON_NUM_THREADS=2 for flex, torch.set_num_threads(2)
# (and OMP_NUM_THREADS=2) for PyTorch. Makes bench/.venv-torch (git-ignored;
# `pip install torch` pulls the CUDA build, ~5 GB, which runs on the CPU) if missing.
set -euo pipefail
cd "$(dirname "$0")/.."

THREADS=2
QUICK=() CASES=() LAYERS=0 REPORT=1 ROUNDS=
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) QUICK=(--quick) ;;
    --rounds) ROUNDS=$2; shift ;;
    --cases) CASES=(--cases "$2"); shift ;;
    --layers) LAYERS=1 ;;
    --no-report) REPORT=0 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
  shift
done
COMMAND="scripts/bench-net.sh${QUICK:+ --quick}${CASES:+ --cases ${CASES[1]}}"
DEFAULT_ROUNDS=2
if [ -n "${QUICK:-}" ]; then DEFAULT_ROUNDS=1; fi
if [ -n "$ROUNDS" ] && [ "$ROUNDS" != "$DEFAULT_ROUNDS" ]; then COMMAND="$COMMAND --rounds $ROUNDS"; fi
ROUNDS=${ROUNDS:-$DEFAULT_ROUNDS}
if [ $LAYERS = 1 ]; then COMMAND="$COMMAND --layers"; fi

PY=bench/.venv-torch/bin/python
if [ ! -x "$PY" ]; then
  echo "[bench] creating bench/.venv-torch" >&2
  python3 -m venv bench/.venv-torch
fi
if ! "$PY" -c "import torch" 2>/dev/null; then
  echo "[bench] installing torch (large download)" >&2
  "$PY" -m pip install --quiet torch
fi

echo "[bench] building examples/net_bench (release)" >&2
cargo build --release --quiet --example net_bench
BIN="${CARGO_TARGET_DIR:-target}/release/examples/net_bench"

OUT=bench/out/net
mkdir -p "$OUT"
load() { cut -d' ' -f1-3 /proc/loadavg; }
LOAD_BEFORE=$(load)
echo "[bench] load average before: $LOAD_BEFORE" >&2

# Case by case, Burn then PyTorch, in rounds: the two figures of a pair are
# taken seconds apart, so that drift in the machine's speed (seen here: the
# same case 1.5x slower for minutes at a time, load average near 0) touches
# both sides alike. Each program starts afresh for each case.
if [ -n "${CASES:-}" ]; then
  IFS=, read -r -a CASE_LIST <<< "${CASES[1]}"
else
  mapfile -t CASE_LIST < <("$BIN" --list)
fi
rm -f "$OUT"/burn.*.jsonl "$OUT"/torch.*.jsonl
for round in $(seq 1 "$ROUNDS"); do
  echo "[bench] round $round of $ROUNDS" >&2
  for case in "${CASE_LIST[@]}"; do
    RAYON_NUM_THREADS=$THREADS "$BIN" "${QUICK[@]}" --cases "$case" >> "$OUT/burn.$round.jsonl" < /dev/null
    tail -1 "$OUT/burn.$round.jsonl" | sed 's/^/burn:  /' >&2
    # PyTorch has no replicas: an `-rN` case is compared with its one-replica step.
    OMP_NUM_THREADS=$THREADS "$PY" bench/net_bench.py --threads $THREADS "${QUICK[@]}" --cases "${case%-r[0-9]*}" \
      >> "$OUT/torch.$round.jsonl" < /dev/null
    tail -1 "$OUT/torch.$round.jsonl" | sed 's/^/torch: /' >&2
  done
done
: > "$OUT/burn-layers.jsonl"
: > "$OUT/torch-layers.jsonl"
if [ $LAYERS = 1 ]; then
  echo "[bench] Burn flex, layers" >&2
  RAYON_NUM_THREADS=$THREADS "$BIN" --layers "${QUICK[@]}" | tee "$OUT/burn-layers.jsonl"
  echo "[bench] PyTorch, layers" >&2
  OMP_NUM_THREADS=$THREADS "$PY" bench/net_bench.py --layers --threads $THREADS "${QUICK[@]}" | tee "$OUT/torch-layers.jsonl"
fi
LOAD_AFTER=$(load)
echo "[bench] load average after: $LOAD_AFTER" >&2

export COMMAND LOAD_BEFORE LOAD_AFTER THREADS REPORT OUT ROUNDS
export TORCH_VERSION=$("$PY" -c "import torch; print(torch.__version__)")
export COMMIT=$(git rev-parse --short HEAD)$([ -z "$(git status --porcelain -- examples/net_bench.rs bench/net_bench.py bench/torch_net.py src/model)" ] || echo " (with uncommitted changes to the benchmark or src/model)")
export CPU_MODEL=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)
export NPROC=$(nproc)
"$PY" - <<'EOF'
import json, os, re, datetime
from pathlib import Path

env = os.environ
out = Path(env["OUT"])
SECTION = "## Network vs PyTorch (CPU)"


def read(name):
    path = out / name
    return [json.loads(l) for l in path.read_text().splitlines() if l.startswith("{")] if path.exists() else []


def rounds(side):
    return [{r["case"]: r for r in read(f"{side}.{i}.jsonl")} for i in range(1, int(env["ROUNDS"]) + 1)]


def best(per_round):
    """Per case: the round with the lowest median."""
    out = {}
    for rnd in per_round:
        for c, r in rnd.items():
            if c not in out or r["ms"] < out[c]["ms"]:
                out[c] = r
    return out


def spread(per_round):
    """Per case: slowest / fastest round median."""
    ms = {}
    for rnd in per_round:
        for c, r in rnd.items():
            ms.setdefault(c, []).append(r["ms"])
    return {c: max(v) / min(v) for c, v in ms.items()}


burn_rounds, torch_rounds = rounds("burn"), rounds("torch")
burn, torch = best(burn_rounds), best(torch_rounds)
burn_spread, torch_spread = spread(burn_rounds), spread(torch_rounds)


def paired_ratio(case, torch_case):
    """Median over rounds of Burn / PyTorch measured back to back in the same round."""
    ratios = sorted(b[case]["ms"] / t[torch_case]["ms"] for b, t in zip(burn_rounds, torch_rounds)
                    if case in b and torch_case in t)
    if not ratios:
        return None
    n = len(ratios)
    return ratios[n // 2] if n % 2 else 0.5 * (ratios[n // 2 - 1] + ratios[n // 2])


notes = {
    "infer-299-b1-unfused": "Burn with nothing folded; PyTorch the same as infer-299-b1",
    "-r2": "Burn on 2 replicas (`lise train --replicas 2`: each half of the batch forward and backward on its own "
           "thread, the gradients averaged); PyTorch the same as the case without `-r2`",
}


def fmt(ms):
    return f"{ms:,.0f}" if ms >= 100 else f"{ms:.1f}"


lines = [
    SECTION,
    "",
    "The scale network of Table 5.2 (MobileNetV2, 1 input channel, head as in `src/model`: linear Dense 1280, "
    "Dense 1 through a softplus; 3,864,257 trainable parameters) in Burn "
    "0.22.1 on the `flex` CPU backend (`simd`, `rayon`) against the same architecture in PyTorch "
    "(`bench/torch_net.py`), in one run on the same machine, one after the other. On `flex` the network "
    "runs its own kernels (`src/model/kernels`, a Burn backend extension): batch norm with its ReLU6 as one "
    "operation, the depthwise 3×3 and 1×1 convolutions forward and backward; folded inference runs channels "
    "last (NHWC). Median wall time of "
    "*runs* runs after warm-up; inputs uniform in [−1, 1]. Inference: Burn `init(&Device::flex()).valid()"
    ".fold_for_inference()` (batch norms folded into the convolutions, the head's two linear dense layers "
    "into one: the same function), reading the output back with `into_data`; PyTorch `eval()` under "
    "`no_grad()`, nothing folded (PyTorch's eager CPU path has no folding; the `-unfused` row shows what "
    "folding is worth in Burn). Training step: forward, MAPE loss (read back), backward, SGD momentum 0.9 "
    "dampening 0; Burn on `Device::flex().autodiff()`. *Cores*: CPU time of all threads / wall time over "
    "the timed runs (PyTorch's OpenMP threads spin while waiting, which counts as busy). "
    f"{env['ROUNDS']} round(s), case by case, Burn then PyTorch back to back (each program started afresh "
    "per case): each ms figure is the case's fastest round (median of its runs); the ratio is the median "
    "over rounds of Burn / PyTorch within a round.",
    "",
    "| case | Burn flex ms | PyTorch ms | ratio Burn/PyTorch | runs | cores Burn / PyTorch |",
    "|---|---:|---:|---:|---:|---:|",
]
for case, b in burn.items():
    torch_case = case if case in torch else re.sub(r"-(unfused|r\d+)$", "", case)
    t = torch.get(torch_case)
    r = paired_ratio(case, torch_case)
    ratio = f"{r:.2f}" if r is not None else "–"
    tms = fmt(t["ms"]) if t else "–"
    tcores = f"{t['cores']:.2f}" if t else "–"
    lines.append(f"| {case} | {fmt(b['ms'])} | {tms} | {ratio} | {b['runs']} | {b['cores']:.2f} / {tcores} |")
lines += [""]
lines += [f"`infer-299-b1-unfused`: {notes['infer-299-b1-unfused']}." if "infer-299-b1-unfused" in burn else ""]
lines += [f"`-r2` rows: {notes['-r2']}." if any(c.endswith("-r2") for c in burn) else ""]
if int(env["ROUNDS"]) > 1:
    worst = lambda sp: max(sp.values(), default=1.0)
    lines += [
        "",
        f"Round-to-round spread (slowest / fastest round median, worst case): Burn {worst(burn_spread):.2f}, "
        f"PyTorch {worst(torch_spread):.2f}; all rounds in `bench/out/net/`.",
    ]

burn_all = read("burn-layers.jsonl")
burn_layers = [r for r in burn_all if r["case"] == "layer"]
variants = [r for r in burn_all if r["case"] == "layer-variant"]
torch_layers = [r for r in read("torch-layers.jsonl") if r["case"] == "layer"]
if burn_layers and torch_layers:
    px, batch = burn_layers[0]["px"], burn_layers[0]["batch"]
    kinds = {}
    for side, rows in (("burn", burn_layers), ("torch", torch_layers)):
        for r in rows:
            k = kinds.setdefault(r["kind"], {"n": 0, "burn": [0.0, 0.0], "torch": [0.0, 0.0]})
            if side == "burn":
                k["n"] += r["count"]
            k[side][0] += r["count"] * r["fwd_ms"]
            k[side][1] += r["count"] * r["train_ms"]
    tot = {s: [sum(k[s][i] for k in kinds.values()) for i in (0, 1)] for s in ("burn", "torch")}
    lines += [
        "",
        f"### Where a training step goes ({px}², batch {batch}), layer by layer",
        "",
        "Each convolution, batch norm (training mode), ReLU6 and residual sum of the network built and timed "
        "alone at its shape in the network, forward and forward + backward of its output's sum (the input's "
        "gradient too, except for the stem), summed over the network per kind. "
        "`--layers` in both programs; rows per shape in `bench/out/net/*-layers.jsonl`. The relu6 rows are "
        "Burn's `activation::relu6` (a clamp) and PyTorch's `nn.ReLU6`, whatever `src/model` uses.",
        "",
        "| kind | layers | Burn fwd ms | PyTorch fwd ms | Burn fwd+bwd ms | PyTorch fwd+bwd ms | ratio fwd+bwd | share of Burn's gap |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    gap = tot["burn"][1] - tot["torch"][1]
    for name, k in sorted(kinds.items(), key=lambda kv: -(kv[1]["burn"][1] - kv[1]["torch"][1])):
        share = (k["burn"][1] - k["torch"][1]) / gap * 100 if gap else 0.0
        lines.append(
            f"| {name} | {k['n']} | {fmt(k['burn'][0])} | {fmt(k['torch'][0])} | {fmt(k['burn'][1])} | "
            f"{fmt(k['torch'][1])} | {k['burn'][1] / k['torch'][1]:.2f} | {share:.0f} % |"
        )
    lines.append(
        f"| **all** | {sum(k['n'] for k in kinds.values())} | {fmt(tot['burn'][0])} | {fmt(tot['torch'][0])} | "
        f"{fmt(tot['burn'][1])} | {fmt(tot['torch'][1])} | {tot['burn'][1] / tot['torch'][1]:.2f} | 100 % |"
    )
    lines += ["", "(The head — pooling, two dense layers — and the optimiser step are not in these rows.)"]
    wg = {s: sum(r["count"] * r.get("wgrad_ms", 0.0) for r in rows if r["kind"].startswith("conv-"))
          for s, rows in (("burn", burn_layers), ("torch", torch_layers))}
    lines += [
        "",
        f"Convolutions with only the weight's gradient (input without gradient), summed: Burn {fmt(wg['burn'])} ms, "
        f"PyTorch {fmt(wg['torch'])} ms.",
    ]
    if variants:
        orig = {(r["kind"], r["shape"]): r for r in burn_layers}
        groups = {}
        for v in variants:
            base = orig[(v["kind"].split(" as ")[0], v["shape"])]
            g = groups.setdefault(v["kind"], [0.0] * 4)
            for i, key in enumerate(("fwd_ms", "train_ms")):
                g[i] += v["count"] * v[key]
                g[2 + i] += base["count"] * base[key]
        lines += [
            "",
            "The same functions written with other Burn tensor ops (`layer-variant` rows; outputs and gradients "
            "checked equal to the layer's, in the example), summed over the layers they would replace:",
            "",
            "| as written in the model | rewritten | fwd ms now → rewritten | fwd+bwd ms now → rewritten |",
            "|---|---|---:|---:|",
        ]
        for kind, (vf, vt, bf, bt) in groups.items():
            base, how = kind.split(" as ", 1)
            lines.append(f"| {base} | as {how} | {fmt(bf)} → {fmt(vf)} | {fmt(bt)} → {fmt(vt)} |")
        inf = [v for v in variants if "infer_ms" in v]
        if inf:
            clamp = sum(v["count"] * v["infer_clamp_ms"] for v in inf)
            rewritten = sum(v["count"] * v["infer_ms"] for v in inf)
            lines += [
                "",
                f"In inference (no autodiff; flex has a native clamp there) the relu6 layers at these shapes take "
                f"{fmt(clamp)} ms as a clamp and {fmt(rewritten)} ms as relu(x) − relu(x − 6).",
            ]

lines += [
    "",
    f"Machine: {env['NPROC']} cores, {env['CPU_MODEL']}; threads: `RAYON_NUM_THREADS={env['THREADS']}` "
    f"(flex), `torch.set_num_threads({env['THREADS']})` and `OMP_NUM_THREADS={env['THREADS']}` (PyTorch "
    f"{env['TORCH_VERSION']}, CPU kernels from its PyPI wheel: oneDNN/MKL). Load average (1, 5, 15 min) "
    f"before {env['LOAD_BEFORE']}, after {env['LOAD_AFTER']}. "
    f"{datetime.date.today().isoformat()}, commit {env['COMMIT']}. "
    f"Reproduce: `{env['COMMAND']}`; raw results in `bench/out/net/` (not committed).",
]
text = "\n".join(l for l in lines) + "\n"
text = re.sub(r"\n{3,}", "\n\n", text)
if env["REPORT"] == "1":
    path = Path("BENCHMARKS.md")
    old = path.read_text() if path.exists() else "# Benchmarks\n"
    pattern = re.compile(r"^" + re.escape(SECTION) + r"\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(old):
        new = pattern.sub(lambda _m: text.rstrip("\n") + "\n\n", old, count=1)
    else:
        new = old.rstrip("\n") + "\n\n" + text.rstrip("\n") + "\n"
    path.write_text(new.rstrip("\n") + "\n")
    print(f"[bench] wrote the section '{SECTION}' of BENCHMARKS.md")
else:
    print(text)
EOF
