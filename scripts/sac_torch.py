"""One SAC update in PyTorch, the same maths and shapes as crisp_learn::sac (CPU).

Actor (tanh-squashed Gaussian, one MLP giving mu and log sigma), twin critics, their targets
(target = 0.8 target + 0.2 online), clipped targets, Adam (1e-3, 0.9/0.999), fixed alpha 0.05,
action L2 penalty 1.0. Inputs: the maze's low level, 124 observation + 3 goal, 4 actions.

Usage: python sac_torch.py --threads N --updates U  -> one JSON line per shape on stdout.
"""
import argparse
import json
import time

import torch
import torch.nn as nn


def mlp(d_in, hidden, d_out, act):
    layers, d = [], d_in
    for h in hidden:
        layers += [nn.Linear(d, h), act()]
        d = h
    layers.append(nn.Linear(d, d_out))
    return nn.Sequential(*layers)


class Sac:
    def __init__(self, obs_dim, action_dim, hidden, act):
        self.actor = mlp(obs_dim, hidden, 2 * action_dim, act)
        self.q1 = mlp(obs_dim + action_dim, hidden, 1, act)
        self.q2 = mlp(obs_dim + action_dim, hidden, 1, act)
        self.t1 = mlp(obs_dim + action_dim, hidden, 1, act)
        self.t2 = mlp(obs_dim + action_dim, hidden, 1, act)
        self.t1.load_state_dict(self.q1.state_dict())
        self.t2.load_state_dict(self.q2.state_dict())
        for p in list(self.t1.parameters()) + list(self.t2.parameters()):
            p.requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=1e-3, betas=(0.9, 0.999), eps=1e-8)
        self.critic_opt = torch.optim.Adam(list(self.q1.parameters()) + list(self.q2.parameters()), lr=1e-3, betas=(0.9, 0.999), eps=1e-8)
        self.action_dim = action_dim

    def sample(self, obs):
        out = self.actor(obs)
        mu, log_std = out[:, : self.action_dim], out[:, self.action_dim :].clamp(-20, 2)
        eps = torch.randn_like(mu)
        a = torch.tanh(mu + log_std.exp() * eps)
        logp = (-0.5 * eps.pow(2) - log_std - 0.9189385332).sum(1, keepdim=True) - torch.log(1 - a.pow(2) + 1e-6).sum(1, keepdim=True)
        return a, logp

    def update(self, obs, actions, rewards, next_obs, gamma=0.99, alpha=0.05):
        with torch.no_grad():
            a2, logp2 = self.sample(next_obs)
            x2 = torch.cat([next_obs, a2], 1)
            y = rewards + gamma * (torch.min(self.t1(x2), self.t2(x2)) - alpha * logp2)
            y = y.clamp(-1 / (1 - gamma), 0)
        x = torch.cat([obs, actions], 1)
        lq = (self.q1(x) - y).pow(2).mean() + (self.q2(x) - y).pow(2).mean()
        self.critic_opt.zero_grad()
        lq.backward()
        self.critic_opt.step()
        a, logp = self.sample(obs)
        xp = torch.cat([obs, a], 1)
        lpi = (alpha * logp - torch.min(self.q1(xp), self.q2(xp))).mean() + a.pow(2).mean()
        self.actor_opt.zero_grad()
        lpi.backward()
        self.actor_opt.step()
        with torch.no_grad():
            for t, o in ((self.t1, self.q1), (self.t2, self.q2)):
                for pt, po in zip(t.parameters(), o.parameters()):
                    pt.mul_(0.8).add_(0.2 * po)


def gemm_gflops(m, n, seconds=1.0):
    """PyTorch's sustained f32 GEMM rate at [m, n] x [n, n] on its threads, in GFLOP/s."""
    a, b = torch.randn(m, n), torch.randn(n, n)
    a @ b
    count, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        a @ b
        count += 1
    return 2.0 * m * n * n * count / (time.perf_counter() - t0) / 1e9


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--updates", type=int, default=50)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    obs_dim, action_dim = 127, 4
    for hidden, batch in (([256] * 3, 256), ([512] * 3, 1024)):
        for name, act in (("tanh", nn.Tanh), ("relu", nn.ReLU)):
            sac = Sac(obs_dim, action_dim, hidden, act)
            obs, nxt = torch.randn(batch, obs_dim), torch.randn(batch, obs_dim)
            actions = torch.rand(batch, action_dim) * 2 - 1
            rewards = -(torch.rand(batch, 1) > 0.2).float()
            for _ in range(3):
                sac.update(obs, actions, rewards, nxt)
            t0 = time.perf_counter()
            for _ in range(args.updates):
                sac.update(obs, actions, rewards, nxt)
            dt = time.perf_counter() - t0
            print(json.dumps({"impl": "pytorch", "torch": torch.__version__, "hidden": hidden, "activation": name, "batch": batch, "threads": args.threads, "updates_per_s": args.updates / dt, "gemm_gflops": gemm_gflops(batch, hidden[0])}), flush=True)


if __name__ == "__main__":
    main()
