"""Exports the scale network (`bench/torch_net.py`) to ONNX for the ONNX
Runtime Web benchmark (`bench/ort_web_bench.mjs`).

Weights are random (fixed seed): the benchmark times the architecture, not a
trained model. The net is exported in eval mode, so batch norm uses its
running statistics (set from random batches) and the exporter folds it into
the convolutions.
The batch axis is dynamic so one file serves batch 1 and batch 16.

    bench/.venv-torch/bin/python bench/export_onnx.py --width 0.35 --input-px 128
    bench/.venv-torch/bin/python bench/export_onnx.py --width 1.0 --input-px 299
"""

import argparse
import os
import sys

import onnx
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from torch_net import ScaleNet  # noqa: E402

OPSET = 18  # supported by torch 2.x's exporter and by onnxruntime-web 1.30


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--width", type=float, default=0.35)
    ap.add_argument("--input-px", type=int, default=128)
    ap.add_argument("--head-width", type=int, default=1280)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="default: bench/out/scale-net-w<width>-<px>.onnx")
    args = ap.parse_args()
    out = args.out or os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "out", f"scale-net-w{args.width:g}-{args.input_px}.onnx"
    )
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)

    torch.manual_seed(args.seed)
    net = ScaleNet(width=args.width, head_width=args.head_width)
    # Output bias as the app's models start (a few px/mm), so softplus is not
    # near zero and the comparison below is not between tiny numbers.
    net.set_output_bias(5.0)
    calibrate_batch_norms(net, args.input_px)
    example = torch.rand(2, 1, args.input_px, args.input_px) * 2 - 1

    torch.onnx.export(
        net,
        (example,),
        out,
        input_names=["patches"],
        output_names=["scale"],
        dynamic_shapes={"x": {0: torch.export.Dim("batch", min=1, max=1024)}},
        opset_version=OPSET,
        dynamo=True,
        external_data=False,  # one self-contained file for the browser to fetch
    )
    model = onnx.load(out)
    onnx.checker.check_model(model)
    print(f"wrote {out} ({os.path.getsize(out) / 1e6:.1f} MB, opset {model.opset_import[0].version})")
    check_with_onnxruntime(net, out, args.input_px)


def calibrate_batch_norms(net: ScaleNet, px: int, batches: int = 4) -> None:
    """Sets every batch norm's running statistics from a few random batches.
    With fresh ones (mean 0, var 1) the default initialisation shrinks the
    signal layer by layer until the output no longer depends on the input
    (all outputs equal to 7 digits), and the check below would pass for the
    wrong reason."""
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.momentum = None  # plain average over the batches
    net.train()
    with torch.no_grad():
        for _ in range(batches):
            net(torch.rand(8, 1, px, px) * 2 - 1)
    net.eval()


def check_with_onnxruntime(net: ScaleNet, path: str, px: int) -> None:
    """Same outputs as torch within 1e-4, at two batch sizes (the axis is dynamic)."""
    try:
        import onnxruntime as ort
    except ImportError:
        print("onnxruntime (python) not installed: output check skipped")
        return
    session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
    for batch in (1, 16):
        x = torch.rand(batch, 1, px, px) * 2 - 1
        with torch.no_grad():
            want = net(x).numpy()
        got = session.run(None, {"patches": x.numpy()})[0]
        diff = float(abs(got - want).max())
        spread = float(want.max() - want.min())
        print(f"onnxruntime {ort.__version__} vs torch, batch {batch}: max |diff| = {diff:.2e} (outputs span {spread:.2e})")
        if got.shape != want.shape or diff > 1e-4:
            sys.exit(f"ONNX output differs from torch (shape {got.shape} vs {want.shape}, diff {diff})")


if __name__ == "__main__":
    main()
