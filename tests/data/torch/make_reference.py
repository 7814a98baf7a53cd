"""Reference values from PyTorch for swarmlens' policy and training tests (tests/policy_torch.rs).

Writes:
  actor54.safetensors - torch.manual_seed(0); nn.Sequential(Linear(54,64), ReLU, Linear(64,64), ReLU,
                        Linear(64,64), ReLU, Linear(64,2), Tanh): the pursuit actor's shape, PyTorch init;
  reference.json      - inputs and outputs of actor54 and of mlp10 (../shap/mlp10.safetensors, the SHAP reference MLP:
                        nn.Sequential(Linear(10,32), ReLU, Linear(32,32), ReLU, Linear(32,2), Tanh));
                        Adam (torch.optim.Adam) trajectories on fixed gradients, with and without weight decay;
                        torch.nn.utils.clip_grad_norm_ on fixed gradients.
Run: python make_reference.py   (torch 2.x, safetensors, numpy)
"""
import json
import numpy as np
import torch
from torch import nn
from safetensors.torch import save_file, load_file

torch.manual_seed(0)
actor = nn.Sequential(nn.Linear(54, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, 2), nn.Tanh())
save_file({k: v.contiguous() for k, v in actor.state_dict().items()}, "actor54.safetensors")
x54 = torch.randn(5, 54)
mlp10 = nn.Sequential(nn.Linear(10, 32), nn.ReLU(), nn.Linear(32, 32), nn.ReLU(), nn.Linear(32, 2), nn.Tanh())
mlp10.load_state_dict(load_file("../shap/mlp10.safetensors"))
x10 = torch.randn(4, 10)

def adam_run(weight_decay):
    p = torch.tensor([[0.5, -1.0, 2.0], [0.1, 0.0, -0.3]], requires_grad=True)
    opt = torch.optim.Adam([p], lr=0.01, weight_decay=weight_decay)
    grads = [torch.tensor([[0.1, -0.2, 0.3], [1.0, 0.0, -5.0]]) * (k + 1) * (-1) ** k for k in range(5)]
    out = []
    for g in grads:
        opt.zero_grad()
        p.grad = g.clone()
        opt.step()
        out.append(p.detach().clone().tolist())
    return {"p0": [[0.5, -1.0, 2.0], [0.1, 0.0, -0.3]], "grads": [g.tolist() for g in grads], "lr": 0.01, "weight_decay": weight_decay, "params_after_each_step": out}

a = torch.zeros(2, 3, requires_grad=True)
b = torch.zeros(4, requires_grad=True)
a.grad = torch.tensor([[3.0, 0.0, 4.0], [0.0, 0.0, 0.0]])
b.grad = torch.tensor([12.0, 0.0, 0.0, 0.0])
norm = torch.nn.utils.clip_grad_norm_([a, b], 1.0)

with torch.no_grad():
    ref = {
        "actor54": {"x": x54.tolist(), "y": actor(x54).tolist()},
        "mlp10": {"x": x10.tolist(), "y": mlp10(x10).tolist()},
        "adam": [adam_run(0.0), adam_run(0.1)],
        "clip": {"grads": [[[3.0, 0.0, 4.0], [0.0, 0.0, 0.0]], [12.0, 0.0, 0.0, 0.0]], "max_norm": 1.0, "norm": float(norm), "clipped": [a.grad.tolist(), b.grad.tolist()]},
        "torch_version": torch.__version__,
    }
json.dump(ref, open("reference.json", "w"), indent=1)
