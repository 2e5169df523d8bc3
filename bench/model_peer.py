#!/usr/bin/python3
"""The motion prior's training step in Python PyTorch eager, as a peer for model_bench.

The same network as core/model (encoder with query time, temporally implicit decoder, the losses of
core/model/losses.cc with the 22-joint term through models/open_body.npz) at the shipped size, batch 16
windows x 100 frames of smooth random motion, forward + backward + Adam. It exists so the C++ step can be
compared with PyTorch on the same machine in the same minutes (issue 13); it is not used by the project.

    /usr/bin/python3 bench/model_peer.py [--threads 2] [--steps 20] [--flush-denormal]   # Debian's python3-torch

Run from the repository root (it reads models/open_body.npz). Prints the mean step time in ms.
"""
import argparse
import math
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

FRAME_FEATURES = 20 * 6 + 3
MODELLED = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]  # SMPL joints with a rotation


def sinusoidal(tau, dim, min_cycles=0.5, max_cycles=50.0):
    half = dim // 2
    exponents = torch.arange(half, dtype=tau.dtype) / max(1, half - 1)
    freqs = 2 * math.pi * min_cycles * (max_cycles / min_cycles) ** exponents
    angles = tau.unsqueeze(-1) * freqs
    return torch.cat([angles.sin(), angles.cos()], -1)


def fourier(x, n):
    freqs = math.pi * 2.0 ** torch.arange(n, dtype=x.dtype)
    angles = x.unsqueeze(-1) * freqs
    return torch.cat([x.unsqueeze(-1), angles.sin(), angles.cos()], -1)


def six_d_to_matrix(s):
    a1, a2 = s[..., :3], s[..., 3:]
    b1 = a1 / a1.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    u2 = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    b2 = u2 / u2.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    return torch.stack([b1, b2, torch.cross(b1, b2, dim=-1)], -1)


def orthonormalize(s):
    m = six_d_to_matrix(s)
    return torch.cat([m[..., :, 0], m[..., :, 1]], -1)


class Prior(nn.Module):
    def __init__(self, m=8, D=256, d=128, layers=3, heads=4, ff=512, width=256, dec_layers=3, freqs=6, S=8):
        super().__init__()
        self.m, self.D, self.d, self.freqs = m, D, d, freqs
        self.frame_embedding = nn.Linear(FRAME_FEATURES, d)
        self.time_embedding = nn.Linear(d, d)
        self.shape_embedding = nn.Linear(S + 1, d)
        self.queries = nn.Parameter(torch.randn(m, d) * 0.02)
        layer = nn.TransformerEncoderLayer(d, heads, ff, 0.1, activation="gelu")
        self.transformer = nn.TransformerEncoder(layer, layers)
        self.head = nn.Linear(d, 2 * D)
        cond = D + S + 1
        self.seg = nn.Sequential(nn.Linear(cond, width // 2), nn.GELU(), nn.Linear(width // 2, width // 2), nn.GELU(),
                                 nn.Linear(width // 2, 5))
        self.motion_code = nn.Linear(cond, width)
        self.motion_time = nn.Linear(2 * (1 + 2 * freqs), width)
        self.hidden = nn.ModuleList([nn.Linear(width, width) for _ in range(dec_layers - 1)])
        self.motion_out = nn.Linear(width, FRAME_FEATURES)

    def encode(self, frames, tau, betas, log_t):
        B = frames.shape[0]
        frame_tokens = self.frame_embedding(frames) + self.time_embedding(sinusoidal(tau, self.d))
        shape_token = self.shape_embedding(torch.cat([betas, log_t.unsqueeze(-1)], -1)).unsqueeze(1)
        queries = self.queries + self.time_embedding(sinusoidal((torch.arange(self.m) + 0.5) / self.m, self.d))
        tokens = torch.cat([queries.expand(B, -1, -1), shape_token, frame_tokens], 1).transpose(0, 1)
        out = self.head(self.transformer(tokens).transpose(0, 1)[:, :self.m])
        return out[..., :self.D], out[..., self.D:]

    def decode(self, z, betas, log_t, tau):
        B, m, n = z.shape[0], self.m, tau.shape[1]
        cond = torch.cat([z, betas.unsqueeze(1).expand(B, m, -1), log_t.view(B, 1, 1).expand(B, m, 1)], -1)
        seg = self.seg(cond)
        durations = torch.softmax(seg[..., 0], -1)
        rigid = seg[..., 1:]
        starts = torch.cumsum(durations, -1) - durations
        centres = starts + durations / 2
        t = tau.unsqueeze(1)
        half = (durations / 2).unsqueeze(-1).clamp_min(1e-4)
        log_g = -((t - centres.unsqueeze(-1)) / half) ** 2
        local = ((t - starts.unsqueeze(-1)) / (2 * half)).clamp(-1, 2)
        features = torch.cat([fourier(t.expand(B, m, n), self.freqs), fourier(local, self.freqs)], -1)
        h = F.gelu(self.motion_code(cond).unsqueeze(2) + self.motion_time(features))
        for layer in self.hidden:
            h = F.gelu(layer(h))
        out = self.motion_out(h)
        identity = torch.tensor([1.0, 0, 0, 0, 1.0, 0])
        rot = out[..., :120].unflatten(-1, (20, 6)) + identity
        trans = out[..., 120:]
        angle = rigid[..., 0].unsqueeze(-1)
        c, s = angle.cos(), angle.sin()

        def turn(v):
            return torch.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], -1)

        root = torch.cat([turn(rot[..., 0, :3]), turn(rot[..., 0, 3:])], -1).unsqueeze(-2)
        rot = torch.cat([root, rot[..., 1:, :]], -2)
        trans = turn(trans) + rigid[..., 1:].unsqueeze(2)
        w = torch.softmax(log_g, 1)
        rotations = orthonormalize((w[..., None, None] * rot).sum(1))
        translation = (w.unsqueeze(-1) * trans).sum(1)
        return rotations, translation, orthonormalize(rot), trans, log_g.exp(), durations


class BodyJoints:
    def __init__(self, path, S=8):
        d = np.load(path)
        self.v = torch.tensor(d["v_template"], dtype=torch.float32)
        self.dirs = torch.tensor(d["shapedirs"][..., :S], dtype=torch.float32)
        self.reg = torch.tensor(d["J_regressor"], dtype=torch.float32)
        self.parents = d["kintree_table"][0].tolist()

    def __call__(self, betas, rotations_6d, translation):
        B, n = rotations_6d.shape[:2]
        rest = self.reg @ (self.v + torch.einsum("vcs,bs->bvc", self.dirs, betas))  # [B, 24, 3]
        R = torch.eye(3).expand(B, n, 24, 3, 3).clone()
        R[:, :, MODELLED] = six_d_to_matrix(rotations_6d)
        world_r, world_p = [R[:, :, 0]], [rest[:, None, 0] + translation]
        for j in range(1, 22):
            p = self.parents[j]
            offset = (rest[:, j] - rest[:, p])[:, None, :, None]
            world_p.append(world_p[p] + (world_r[p] @ offset)[..., 0])
            world_r.append(world_r[p] @ R[:, :, j])
        return torch.stack(world_p, 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--flush-denormal", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(args.flush_denormal)
    torch.manual_seed(0)
    prior = Prior()
    body = BodyJoints("models/open_body.npz")
    adam = torch.optim.Adam(prior.parameters(), 1e-4)
    B, n = 16, 100
    tau = torch.sort(torch.rand(B, n), 1)[0]
    tau = (tau - tau[:, :1]) / (tau[:, -1:] - tau[:, :1])
    angles = 0.3 * torch.sin(tau.view(B, n, 1, 1) * 4 + torch.randn(B, 1, 20, 3))
    rot_m = torch.matrix_exp(torch.cross(torch.eye(3).expand(B, n, 20, 3, 3), angles.unsqueeze(-2).expand(B, n, 20, 3, 3),
                                         dim=-1))
    target_rot = torch.cat([rot_m[..., :, 0], rot_m[..., :, 1]], -1)
    target_trans = torch.randn(B, n, 3) * 0.1
    betas, log_t = torch.zeros(B, 8), torch.full((B,), math.log(4.0))
    truth = body(betas, target_rot, target_trans)
    times = []
    for step in range(args.steps + 3):
        start = time.perf_counter()
        mu, log_sigma = prior.encode(torch.cat([target_rot.flatten(-2), target_trans], -1), tau, betas, log_t)
        z = mu + torch.randn_like(mu) * log_sigma.exp()
        rot, trans, prim_rot, prim_trans, gauss, durations = prior.decode(z, betas, log_t, tau)
        loss_rot = ((rot - target_rot) ** 2).sum((-1, -2)).mean()
        loss_trans = ((trans - target_trans) ** 2).sum(-1).mean()
        seg_err = ((prim_rot - target_rot.unsqueeze(1)) ** 2).sum((-1, -2)) + \
            100 * ((prim_trans - target_trans.unsqueeze(1)) ** 2).sum(-1)
        loss_seg = (gauss * seg_err).mean(1).mean()
        kl = (0.5 * (mu ** 2 + (2 * log_sigma).exp() - 1 - 2 * log_sigma)).sum(-1).mean()
        reg = ((durations - 1 / 8) ** 2).sum(-1).mean()
        joints = ((body(betas, rot, trans) - truth) ** 2).sum((-1, -2)).mean()
        loss = loss_rot + 100 * loss_trans + loss_seg + 1e-4 * kl + 0.01 * reg + joints
        adam.zero_grad()
        loss.backward()
        adam.step()
        if step >= 3:  # warm-up steps are not timed
            times.append(time.perf_counter() - start)
    ms = 1000 * sum(times) / len(times)
    print(f"python peer train step (shipped size, batch 16 x 100, {args.threads} threads, "
          f"denormals {'flushed' if args.flush_denormal else 'kept'}): {ms:.0f} ms (min {1000 * min(times):.0f})")


if __name__ == "__main__":
    main()
