"""PyTorch side of the network benchmark: the cases of examples/net_bench.rs,
timed the same way (median of N runs after warm-up), one JSON line each,
with the mean number of busy cores over the timed runs (CPU time / wall).

    python bench/net_bench.py [--quick] [--cases infer-299-b1,train-128-b32] [--threads 2]
    python bench/net_bench.py --layers [--layer-px 128] [--layer-batch 32]

Inference runs in eval() under no_grad() with the batch norms left in place
(PyTorch does not fold them here; Burn's figures are for its folded network,
plus one unfused case). A training step: forward, MAPE loss, backward, SGD
with momentum 0.9 (dampening 0).
"""

import argparse
import json
import os
import statistics
import sys
import time

import torch
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_net import STAGES, ScaleNet, make_divisible  # noqa: E402

# (name, runs, quick runs), as in examples/net_bench.rs.
CASES = [
    ("infer-299-b1", 30, 5),
    ("infer-299-b1-unfused", 30, 5),
    ("infer-299-b16", 10, 2),
    ("infer-128-b1", 50, 5),
    ("infer-128-b16", 15, 3),
    ("train-128-b32", 8, 2),
    ("train-299-b32", 3, 1),
]


def median_ms(warmup, runs, f):
    """Median wall ms of `runs` calls after `warmup`, and mean busy cores (CPU time / wall)."""
    for _ in range(warmup):
        f()
    times = []
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(runs):
        start = time.perf_counter()
        f()
        times.append((time.perf_counter() - start) * 1e3)
    cores = (time.process_time() - cpu) / (time.perf_counter() - wall)
    return statistics.median(times), cores


def mape_loss(predicted, target):
    return (predicted - target).abs().div(target).mean() * 100.0


def run_case(name, runs):
    parts = name.split("-")
    train, px, batch = parts[0] == "train", int(parts[1]), int(parts[2][1:])
    torch.manual_seed(1)
    net = ScaleNet()
    net.set_output_bias(5.0)
    x = torch.rand(batch, 1, px, px) * 2.0 - 1.0
    if train:
        net.train()
        y = torch.rand(batch, 1) * 5.0 + 3.0
        optim = torch.optim.SGD(net.parameters(), lr=1e-4, momentum=0.9, dampening=0.0)

        def step():
            optim.zero_grad(set_to_none=True)
            loss = mape_loss(net(x), y)
            loss.item()
            loss.backward()
            optim.step()

        return median_ms(1 if px > 200 else 2, runs, step)
    net.eval()

    def infer():
        with torch.no_grad():
            net(x).numpy()

    # "-unfused" is the same for PyTorch: its batch norms are never folded here.
    return median_ms(3, runs, infer)


# Layers on their own, as in examples/net_bench.rs `--layers`.


def conv_out(h, k, stride):
    return (h + 2 * (k // 2) - k) // stride + 1


def layers(px):
    ops = []

    def unit(kind, cin, cout, k, stride, groups, h, act):
        out = conv_out(h, k, stride)
        ops.append(("conv", kind, cin, cout, k, stride, groups, h))
        ops.append(("batch-norm", cout, out))
        if act:
            ops.append(("relu6", cout, out))
        return out

    c = make_divisible(32.0)
    h = unit("conv-stem-3x3", 1, c, 3, 2, 1, px, True)
    for t, out_c, n, s in STAGES:
        out_c = make_divisible(out_c)
        for repeat in range(n):
            stride = s if repeat == 0 else 1
            hidden = c * t
            if t != 1:
                unit("conv-1x1-expand", c, hidden, 1, 1, 1, h, True)
            h_out = unit("conv-dw-3x3", hidden, hidden, 3, stride, hidden, h, True)
            unit("conv-1x1-project", hidden, out_c, 1, 1, 1, h_out, False)
            if stride == 1 and c == out_c:
                ops.append(("residual-add", out_c, h_out))
            c, h = out_c, h_out
    unit("conv-1x1-last", c, 1280, 1, 1, 1, h, True)
    return ops


def run_layers(px, batch, runs):
    distinct = {}
    for op in layers(px):
        distinct[op] = distinct.get(op, 0) + 1
    torch.manual_seed(2)
    for op, count in distinct.items():
        if op[0] == "conv":
            _, kind, cin, cout, k, stride, groups, h = op
            layer = nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, groups=groups, bias=False)
            shape_in = (batch, cin, h, h)
            shape = f"{cin}->{cout} k{k} s{stride} at {h}x{h}"
        else:
            kind, c, h = op
            shape_in = (batch, c, h, h)
            shape = f"{c} ch at {h}x{h}"
            if kind == "batch-norm":
                layer = nn.BatchNorm2d(c).train()
            elif kind == "relu6":
                layer = nn.ReLU6()  # not in place: the input is reused between runs
            else:
                other = torch.randn(shape_in, requires_grad=True)
                layer = lambda x, other=other: x + other  # noqa: E731
        stem = kind == "conv-stem-3x3"
        data = torch.randn(shape_in)
        x = data.clone().requires_grad_(not stem)
        fwd, _ = median_ms(3, runs, lambda: layer(x))

        def backward(x):
            layer(x).sum().backward()
            x.grad = None
            if op[0] == "conv":
                layer.weight.grad = None

        t, cores = median_ms(3, runs, lambda: backward(x))
        row = {"case": "layer", "px": px, "batch": batch, "kind": kind, "shape": shape, "count": count,
               "fwd_ms": round(fwd, 3), "train_ms": round(t, 3)}
        if op[0] == "conv":
            # The weight's gradient alone: an input without gradient.
            row["wgrad_ms"] = round(median_ms(3, runs, lambda: backward(data))[0], 3) if not stem else row["train_ms"]
        row.update({"cores": round(cores, 2), "runs": runs})
        print(json.dumps(row), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", help="comma-separated case names")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads (default 2)")
    ap.add_argument("--layers", action="store_true")
    ap.add_argument("--layer-px", type=int, default=128)
    ap.add_argument("--layer-batch", type=int, default=32)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    if args.layers:
        run_layers(args.layer_px, args.layer_batch, 3 if args.quick else 7)
        return
    names = [c[0] for c in CASES]
    selected = args.cases.split(",") if args.cases else names
    for s in selected:
        if s not in names:
            sys.exit(f"unknown case {s}; known: {names}")
    for name, runs, quick_runs in CASES:
        if name in selected:
            n = quick_runs if args.quick else runs
            ms, cores = run_case(name, n)
            print(json.dumps({"case": name, "ms": round(ms, 2), "runs": n, "cores": round(cores, 2)}), flush=True)


if __name__ == "__main__":
    main()
