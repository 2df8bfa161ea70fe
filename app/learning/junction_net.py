"""The junction guide's network (PyTorch, training only): a small convolutional classifier.

Seven 3x3 convolutions with batch norm and ReLU, four of them of stride 2 (64 -> 32 -> 16 -> 8
-> 4 pixels), then two fully connected layers to one logit per heading bin. About 15 million
multiply-adds a crop: the tracer runs it at every step near another cable. The application
runs the exported ONNX file through onnxruntime
(:mod:`app.perception.junction_model`) and never imports this module.
"""

from __future__ import annotations

import torch
from torch import nn

from app.learning.segmenter_net import conv_bn_relu
from app.perception.junction_model import CROP_PX, HEADING_BINS_DEG


class JunctionNet(nn.Module):
    """N x 3 x CROP_PX x CROP_PX crops -> N x len(HEADING_BINS_DEG) heading logits."""

    def __init__(self, channels: tuple[int, int, int, int] = (16, 32, 48, 64)) -> None:
        super().__init__()
        c1, c2, c3, c4 = channels
        self.channels = channels
        self.features = nn.Sequential(
            conv_bn_relu(3, c1, 2),
            conv_bn_relu(c1, c2, 2),
            conv_bn_relu(c2, c3),
            conv_bn_relu(c3, c3),
            conv_bn_relu(c3, c4, 2),
            conv_bn_relu(c4, c4),
            conv_bn_relu(c4, c4, 2),
        )
        side = CROP_PX // 16
        self.head = nn.Sequential(
            nn.Flatten(),
            nn.Linear(c4 * side * side, 128),
            nn.ReLU(inplace=True),
            nn.Linear(128, len(HEADING_BINS_DEG)),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))
