"""The scale network of Table 5.2 in PyTorch, the same architecture as
`src/model/mod.rs` (MobileNetV2 on one input channel with the regression
head), for timing beside Burn (`bench/net_bench.py`) and for export.

The head follows the Rust model as it stands: global average pool, a linear
Dense 1280 (no activation) and Dense 1 through a softplus (`head="softplus"`);
`head="relu"` gives the earlier ReLU after both dense layers. The parameter
count is the same either way.

    python bench/torch_net.py      # prints the parameter count (3,864,257 at width 1)
"""

import math

import torch
from torch import nn

# Bottleneck stages: expansion t, output channels c, repeats n, first stride s.
STAGES = [(1, 16, 1, 1), (6, 24, 2, 2), (6, 32, 3, 2), (6, 64, 4, 2), (6, 96, 3, 1), (6, 160, 3, 2), (6, 320, 1, 1)]


def make_divisible(v: float) -> int:
    """A multiple of 8 near `v`, never more than 10 % below it (as in src/model/mod.rs)."""
    rounded = max(int((v + 4.0) // 8.0) * 8, 8)
    return rounded + 8 if rounded < 0.9 * v else rounded


class ConvUnit(nn.Sequential):
    """Convolution (no bias), batch norm, optional ReLU6; padded to keep the size at stride 1."""

    def __init__(self, cin: int, cout: int, kernel: int, stride: int = 1, groups: int = 1, relu6: bool = True):
        layers = [
            nn.Conv2d(cin, cout, kernel, stride=stride, padding=kernel // 2, groups=groups, bias=False),
            nn.BatchNorm2d(cout),
        ]
        if relu6:
            layers.append(nn.ReLU6(inplace=True))
        super().__init__(*layers)


class InvertedResidual(nn.Module):
    """1×1 expansion (skipped at t = 1), depthwise 3×3 at the stride, linear 1×1 projection."""

    def __init__(self, cin: int, cout: int, expansion: int, stride: int):
        super().__init__()
        hidden = cin * expansion
        layers = []
        if expansion != 1:
            layers.append(ConvUnit(cin, hidden, 1))
        layers.append(ConvUnit(hidden, hidden, 3, stride=stride, groups=hidden))
        layers.append(ConvUnit(hidden, cout, 1, relu6=False))
        self.body = nn.Sequential(*layers)
        self.residual = stride == 1 and cin == cout

    def forward(self, x):
        y = self.body(x)
        return x + y if self.residual else y


class ScaleNet(nn.Module):
    def __init__(self, width: float = 1.0, head_width: int = 1280, in_channels: int = 1, head: str = "softplus"):
        super().__init__()
        if head not in ("softplus", "relu"):
            raise ValueError(f"head {head!r}: 'softplus' or 'relu'")
        self.head = head
        stem = make_divisible(32.0 * width)
        last = make_divisible(1280.0 * width) if width > 1.0 else 1280
        layers = [ConvUnit(in_channels, stem, 3, stride=2)]
        channels = stem
        for t, c, n, s in STAGES:
            out = make_divisible(c * width)
            for repeat in range(n):
                layers.append(InvertedResidual(channels, out, t, s if repeat == 0 else 1))
                channels = out
        layers.append(ConvUnit(channels, last, 1))
        self.features = nn.Sequential(*layers)
        self.dense = nn.Linear(last, head_width)
        self.output = nn.Linear(head_width, 1)

    def forward(self, x):
        x = self.features(x)
        x = x.mean(dim=(2, 3))
        if self.head == "relu":
            return torch.relu(self.output(torch.relu(self.dense(x))))
        return nn.functional.softplus(self.output(self.dense(x)))

    def set_output_bias(self, scale: float) -> None:
        """Starts the output near `scale` px/mm, as `ScaleNet::with_output_bias` does."""
        bias = scale if self.head == "relu" or scale > 20.0 else math.log(math.expm1(max(scale, 1e-6)))
        with torch.no_grad():
            self.output.bias.fill_(bias)


def trainable_params(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters() if p.requires_grad)


if __name__ == "__main__":
    net = ScaleNet()
    n = trainable_params(net)
    print(f"trainable parameters at width 1: {n:,}")
    assert n == 3_864_257, n
    with torch.no_grad():
        y = net.eval()(torch.zeros(2, 1, 299, 299))
    assert y.shape == (2, 1), y.shape
