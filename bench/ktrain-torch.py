# SPDX-License-Identifier: MIT
"""ktrain-torch.py - the same nets in PyTorch, for bench/ktrain.sh.

usage: python3 ktrain-torch.py train CELL H D [BATCHES]
       python3 ktrain-torch.py rollout CELL H D [WINDOWS]

train: samples per second of training (5-step windows of 100 features,
batch 32, 2 recurrent layers of H, 2 dense relu layers of D, MSE, Adam),
rollout: batch-1 windows per second of inference.  Prints one number.
"""
import sys
import time

import torch

torch.set_num_threads(2)
mode, cell, H, D = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
n = int(sys.argv[5]) if len(sys.argv) > 5 else 0
F, T, B = 100, 5, 32
rnn = {"lstm": torch.nn.LSTM, "gru": torch.nn.GRU, "rnn": torch.nn.RNN}[cell]


class Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.rec = rnn(F, H, num_layers=2, batch_first=True)
        self.dense = torch.nn.Sequential(
            torch.nn.Linear(H, D), torch.nn.ReLU(),
            torch.nn.Linear(D, D), torch.nn.ReLU(), torch.nn.Linear(D, F))

    def forward(self, x):
        y, _ = self.rec(x)
        return self.dense(y[:, -1])


net = Net()
if mode == "train":
    n = n or 20
    opt = torch.optim.Adam(net.parameters(), lr=1e-4, eps=1e-7)
    x, t = torch.randn(B, T, F), torch.randn(B, F)
    for i in range(n + 3):
        if i == 3:
            t0 = time.perf_counter()
        opt.zero_grad()
        loss = torch.nn.functional.mse_loss(net(x), t)
        loss.backward()
        opt.step()
    print("%.1f" % (n * B / (time.perf_counter() - t0)))
else:
    n = n or 200
    x = torch.randn(1, T, F)
    with torch.no_grad():
        for i in range(n + 5):
            if i == 5:
                t0 = time.perf_counter()
            y = net(x)
            x = torch.cat([x[:, 1:], y[:, None]], 1)
    print("%.1f" % (n / (time.perf_counter() - t0)))
