"""The learned segmenter's network (PyTorch, training only): a small encoder-decoder.

Four stride-2 stages (1/2 .. 1/16 of the input) of two 3x3 convolutions each, batch norm and
ReLU; the decoder upsamples, adds the encoder's feature of the same scale (through a 1x1
projection, like a feature pyramid, which is cheaper than concatenation), and smooths with one
3x3 convolution. The head gives one logit per pixel at half the input's resolution; the
inference code resizes it. The receptive field is about 130 input pixels, some 20-50 cable
widths, enough context to tell a cable from a thin printed line or the edge of a sheet.

This module imports torch: the application never imports it (it runs the exported ONNX file
through onnxruntime, :mod:`app.perception.learned_segmentation`).
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812


def conv_bn_relu(c_in: int, c_out: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class SegmenterNet(nn.Module):
    """RGB (normalised, N x 3 x H x W, H and W multiples of 16) -> cable logits at H/2 x W/2."""

    def __init__(self, channels: tuple[int, int, int, int] = (12, 20, 32, 48)) -> None:
        super().__init__()
        c1, c2, c3, c4 = channels
        self.channels = channels
        self.enc1 = nn.Sequential(conv_bn_relu(3, c1, 2), conv_bn_relu(c1, c1))
        self.enc2 = nn.Sequential(conv_bn_relu(c1, c2, 2), conv_bn_relu(c2, c2))
        self.enc3 = nn.Sequential(conv_bn_relu(c2, c3, 2), conv_bn_relu(c3, c3))
        self.enc4 = nn.Sequential(conv_bn_relu(c3, c4, 2), conv_bn_relu(c4, c4, dilation=2))
        self.lat3 = nn.Conv2d(c4, c3, 1)
        self.dec3 = conv_bn_relu(c3, c3)
        self.lat2 = nn.Conv2d(c3, c2, 1)
        self.dec2 = conv_bn_relu(c2, c2)
        self.lat1 = nn.Conv2d(c2, c1, 1)
        self.dec1 = conv_bn_relu(c1, c1)
        self.head = nn.Conv2d(c1, 1, 1)

    @staticmethod
    def _up(x: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e1 = self.enc1(x)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        e4 = self.enc4(e3)
        d3 = self.dec3(e3 + self._up(self.lat3(e4), e3))
        d2 = self.dec2(e2 + self._up(self.lat2(d3), e2))
        d1 = self.dec1(e1 + self._up(self.lat1(d2), e1))
        return self.head(d1)
