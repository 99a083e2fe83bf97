"""Q-networks: the paper's DQN baseline and its improved IDQN, built from a :class:`NetworkConfig`.

Both map a flat float32 observation ``(B, obs_dim)`` to 27 Q-values ``(B, 27)``.

``dqn`` (the baseline): ``Linear -> PReLU`` repeated (two hidden layers of 256), then a linear
head.

``idqn`` follows the paper's equations (1)-(17), numbered here as the issue lists them::

    (1)      h0  = ReLU(LN(W0 x + b0))                     input embedding
    (2)-(5)  r   = ReLU(LN(W2 ReLU(LN(W1 h0 + b1)) + b2) + h0)   residual block
    (6)-(10) Q_i = r Wq_i, K_i = r Wk_i, V_i = r Wv_i;
             head_i = softmax(Q_i K_i^T / sqrt(d_k)) V_i;  MHA = [head_1..head_8] Wo
    (11)     a   = LN(r + MHA)                             Add & Norm
    (12)-(13) f  = W4 ReLU(W3 a + b3) + b4                 feed-forward
    (14)     t   = LN(a + f)                               Add & Norm
    (15)-(16) q  = W5 ReLU(t) + b5                         Q-values of the 27 actions
    (17)     q   = LN(q)   (optional output LayerNorm, ``output_norm``)

Applied to one state vector, attention over a single token is only a linear map (the softmax
of one score is 1). So by default (``tokens="grouped"``) the observation is cut into tokens by
the env's ``observation_layout``: one token for the robot/goal state, one per group of
``rays_per_token`` sensing rays (with their closing speeds when observed), one for the
cost-to-go guidance, one per sensed mover and one per sensed swarm-mate (sets of variable
size: absent ones are masked), each with a learned position embedding; (1)-(14) run per token
and attention mixes them, and the state token's output feeds (15)-(17). ``tokens="single"`` is
the paper's literal one-token network, kept for comparison.

Ablation switches (idqn only, all on by default; the paper's Table 1 removes one at a time):
``attention=False`` removes the Transformer block (6)-(14) and reads out the *mean* of the
tokens instead of the state token (else the ray tokens would reach nothing); ``residual=False``
removes the block (2)-(5); ``layer_norm=False`` makes every LN of (1)-(14) the identity.

A ``layout`` also says what the network reads: columns that no group of it names (the groups
``EnvSettings.drop`` removes from the policy's input) are ignored. Every env layout names all
columns, so a network built from one reads the whole observation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import torch
from torch import nn

from nanonav.env.observations import MOVER_TOKEN
from nanonav.world.physics import N_ACTIONS
from nanonav.world.validate import check_settings, flag, one_of, whole

ARCHS = ("dqn", "idqn")

#: Observation groups read as sets of tokens (``MOVER_TOKEN`` values each, the last saying
#: present), with the attribute names of their embedding and columns (kept: saved weights).
SET_GROUPS = (("movers", "mover"), ("robots", "robot"))
TOKEN_MODES = ("grouped", "single")
#: NetworkConfig switches that remove a part of IDQN (ablations); the dqn must keep them on.
IDQN_SWITCHES = ("attention", "residual", "layer_norm")


@dataclass(frozen=True)
class NetworkConfig:
    """Shape of a Q-network.

    Attributes:
        arch: ``dqn`` (Linear+PReLU MLP) or ``idqn`` (eqs. (1)-(17)).
        hidden: dqn: width of each hidden layer (units).
        layers: dqn: number of hidden layers.
        d_model: idqn: token width (units); must divide by ``heads``.
        heads: idqn: attention heads (the paper uses 8).
        ff: idqn: feed-forward width of the Transformer block (units).
        tokens: idqn: ``grouped`` (state token + ray tokens) or ``single`` (the literal form).
        rays_per_token: idqn grouped: sensing rays per token.
        output_norm: idqn: apply the output LayerNorm of eq. (17).
        goal_direction: append the unit vector towards the goal (computed from the ``goal``
            group) to the state features. The observation gives (g - p) / L, whose scale
            shrinks near the goal; a network cannot easily divide by its norm, yet the
            direction is what steering needs at every distance.
        approach_features: also append log goal distance, closing and sideways speed (see
            :class:`GoalDirection`): policies without them reached 1-3 mm of the goal and
            circled it until the step limit.
        attention: idqn: keep the Transformer block, eqs. (6)-(14) (multi-head attention, Add &
            Norm (11), feed-forward (12)-(13), Add & Norm (14)). False removes all of it; the
            residual block's tokens are then mean-pooled into (15) (with attention the state
            token is read out; with ``tokens="single"`` the mean of one token is that token,
            so the paper's literal form simply loses (6)-(14)). Ablation switch.
        residual: idqn: keep the residual block, eqs. (2)-(5). False removes the whole block
            (both Linear+LN layers and the skip), so (1) feeds (6) directly: the paper's
            ablation is "w/o residual block", and two plain layers without the skip would
            measure the skip connection, not the block. Ablation switch.
        layer_norm: idqn: the LayerNorms of eqs. (1), (2)-(5), (11) and (14); False makes each
            the identity. The output LayerNorm (17) follows ``output_norm`` only. Ablation
            switch.
    """

    arch: str = one_of("idqn", ARCHS)
    hidden: int = whole(256, low=1)
    layers: int = whole(2, low=1)
    d_model: int = whole(64, low=1)
    heads: int = whole(8, low=1)
    ff: int = whole(128, low=1)
    tokens: str = one_of("grouped", TOKEN_MODES)
    rays_per_token: int = whole(1, low=1)
    output_norm: bool = flag(False)
    goal_direction: bool = flag(True)
    approach_features: bool = flag(False)
    attention: bool = flag(True)
    residual: bool = flag(True)
    layer_norm: bool = flag(True)

    def __post_init__(self) -> None:
        check_settings(self, "network.")
        if self.d_model % self.heads:
            raise ValueError(
                f"network.d_model: {self.d_model} must be divisible by heads={self.heads}"
            )
        for name in IDQN_SWITCHES:
            if self.arch == "dqn" and not getattr(self, name):
                raise ValueError(f"network.{name}: the dqn has no {name.replace('_', ' ')} to "
                                 "remove (an idqn switch: leave it true or use arch idqn)")


class GoalDirection(nn.Module):
    """Derived goal features appended to the input (fixed, no weights).

    ``u = goal / max(|goal|, eps)``, the unit vector to the goal. With ``approach`` also
    ``log(|goal| + 1e-3)`` (resolves the last millimetres, where ``|goal|`` is about 0.01),
    the closing speed ``v . u`` and the sideways speed ``|v - (v . u) u|`` (an orbit around
    the goal shows as sideways speed with no closing speed).
    """

    def __init__(self, goal: slice | None, velocity: slice | None = None,
                 approach: bool = False) -> None:
        super().__init__()
        self.goal = goal
        self.velocity = velocity if approach else None
        dims = (goal.stop - goal.start) if goal is not None else 0
        self.extra = dims + (3 if (goal is not None and self.velocity is not None) else 0)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.goal is None:
            return obs
        g = obs[:, self.goal]
        norm = g.norm(dim=1, keepdim=True)
        u = g / norm.clamp_min(1e-6)
        parts = [obs, u]
        if self.velocity is not None:
            v = obs[:, self.velocity]
            closing = (v * u).sum(dim=1, keepdim=True)
            side = (v - closing * u).norm(dim=1, keepdim=True)
            parts += [torch.log(norm + 1e-3), closing, side]
        return torch.cat(parts, dim=1)


def _goal_features(layout: Mapping[str, slice] | None, config: NetworkConfig) -> GoalDirection:
    if not config.goal_direction or not layout or "goal" not in layout:
        return GoalDirection(None)
    return GoalDirection(layout["goal"], layout.get("velocity"), config.approach_features)


def _read_columns(obs_dim: int, layout: Mapping[str, slice] | None) -> torch.Tensor:
    """Boolean mask of the observation columns some group of ``layout`` names (all without
    a layout): the network reads only these."""
    if not layout:
        return torch.ones(obs_dim, dtype=torch.bool)
    seen = torch.zeros(obs_dim, dtype=torch.bool)
    for sl in layout.values():
        seen[sl] = True
    return seen


class DQNNet(nn.Module):
    """The baseline: ``layers`` x (Linear -> PReLU) of width ``hidden``, then Linear to Q.

    ``columns``: the observation columns it reads (None: all of them).
    """

    def __init__(self, obs_dim: int, n_actions: int = N_ACTIONS, hidden: int = 256,
                 layers: int = 2, features: GoalDirection | None = None,
                 columns: torch.Tensor | None = None) -> None:
        super().__init__()
        self.features = features or GoalDirection(None)
        if columns is not None:  # read these columns and the appended goal features
            extra = torch.arange(obs_dim, obs_dim + self.features.extra)
            self.register_buffer("cols", torch.cat([columns, extra]), persistent=False)
        else:
            self.cols = None
        mods: list[nn.Module] = []
        width = (obs_dim if columns is None else len(columns)) + self.features.extra
        for _ in range(layers):
            mods += [nn.Linear(width, hidden), nn.PReLU(hidden)]
            width = hidden
        mods.append(nn.Linear(width, n_actions))
        self.net = nn.Sequential(*mods)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = self.features(obs)
        return self.net(x if self.cols is None else x[:, self.cols])


def _norm(width: int, on: bool) -> nn.Module:
    """A LayerNorm, or the identity for the w/o-LayerNorm ablation."""
    return nn.LayerNorm(width) if on else nn.Identity()


class ResidualBlock(nn.Module):
    """Eqs. (2)-(5): two Linear+LayerNorm layers with a skip connection, then ReLU."""

    def __init__(self, width: int, layer_norm: bool = True) -> None:
        super().__init__()
        self.fc1, self.ln1 = nn.Linear(width, width), _norm(width, layer_norm)
        self.fc2, self.ln2 = nn.Linear(width, width), _norm(width, layer_norm)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        z = torch.relu(self.ln1(self.fc1(h)))
        return torch.relu(self.ln2(self.fc2(z)) + h)


class TransformerBlock(nn.Module):
    """Eqs. (6)-(14): multi-head self-attention, Add & Norm, feed-forward, Add & Norm."""

    def __init__(self, width: int, heads: int, ff: int, layer_norm: bool = True) -> None:
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(width, 3 * width)  # Wq, Wk, Wv of all heads at once
        self.out = nn.Linear(width, width)  # Wo
        self.ln1 = _norm(width, layer_norm)
        self.ff = nn.Sequential(nn.Linear(width, ff), nn.ReLU(), nn.Linear(ff, width))
        self.ln2 = _norm(width, layer_norm)

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """``x``: ``(B, T, width)`` tokens; ``mask``: ``(B, T)``, False for tokens no token
        may attend to (absent movers)."""
        b, t, w = x.shape
        qkv = self.qkv(x).view(b, t, 3, self.heads, w // self.heads).permute(2, 0, 3, 1, 4)
        keys = None if mask is None else mask[:, None, None, :]
        att = nn.functional.scaled_dot_product_attention(qkv[0], qkv[1], qkv[2], attn_mask=keys)
        att = att.transpose(1, 2).reshape(b, t, w)
        a = self.ln1(x + self.out(att))
        return self.ln2(a + self.ff(a))


class IDQNNet(nn.Module):
    """The improved DQN, eqs. (1)-(17), over tokens of the observation (see module docstring).

    Args:
        obs_dim: length of the flat observation.
        layout: named slices of the observation (``env.observation_layout``); the group
            ``"rays"`` becomes ray tokens (each also reading its rays' ``ray_speed`` when the
            layout has it), ``"guidance"`` one guidance token, ``"movers"`` one token per
            mover and ``"robots"`` one per sensed swarm-mate (each masked out of attention
            and pooling when its ``present`` value is 0),
            every other group the state token; columns no group names are not read.
            Without a layout, or with ``tokens="single"``, the whole (read) observation is
            one token.
        config: the network shape and the ablation switches (``attention``, ``residual``,
            ``layer_norm``).
    """

    def __init__(self, obs_dim: int, layout: Mapping[str, slice] | None,
                 config: NetworkConfig, n_actions: int = N_ACTIONS) -> None:
        super().__init__()
        idx = torch.arange(obs_dim)
        read = _read_columns(obs_dim, layout)
        grouped = bool(layout) and config.tokens == "grouped"
        state_mask = read.clone()
        rays = layout.get("rays") if grouped else None
        n_tok = 1
        if rays is not None and len(idx[rays]) > 0:
            ray_idx = idx[rays]
            state_mask[ray_idx] = False
            g = config.rays_per_token
            n_rt = math.ceil(len(ray_idx) / g)
            pad = n_rt * g - len(ray_idx)
            # Pad the last group by repeating its last ray (an input, not a new feature).
            ray_idx = torch.cat([ray_idx, ray_idx[-1:].repeat(pad)])
            cols = [ray_idx.view(n_rt, g)]
            speed = layout.get("ray_speed")
            if speed is not None:  # each ray token also reads its rays' closing speeds
                speed_idx = idx[speed]
                state_mask[speed_idx] = False
                cols.append(torch.cat([speed_idx, speed_idx[-1:].repeat(pad)]).view(n_rt, g))
            self.register_buffer("ray_idx", torch.cat(cols, dim=1), persistent=False)
            self.ray_embed = nn.Linear(self.ray_idx.shape[1], config.d_model)
            n_tok += n_rt
        else:
            self.ray_idx = None
            self.ray_embed = None
        guide = layout.get("guidance") if grouped else None
        self.guide_embed = None
        if guide is not None:  # the guidance token: cost-to-go direction, progress, detour
            state_mask[idx[guide]] = False
            self.register_buffer("guide_idx", idx[guide], persistent=False)
            self.guide_embed = nn.Linear(len(self.guide_idx), config.d_model)
            n_tok += 1
        # Set tokens: one per sensed mover and one per sensed swarm-mate, masked when absent.
        self.mover_embed = self.robot_embed = None
        for group, name in SET_GROUPS:
            sl = layout.get(group) if grouped else None
            if sl is not None:
                cols = idx[sl]
                state_mask[cols] = False
                self.register_buffer(f"{name}_idx", cols.view(-1, MOVER_TOKEN), persistent=False)
                setattr(self, f"{name}_embed", nn.Linear(MOVER_TOKEN, config.d_model))
                n_tok += len(cols) // MOVER_TOKEN
        self.register_buffer("state_idx", idx[state_mask], persistent=False)
        set_mode = n_tok > 1
        self.pos = None
        if set_mode:
            self.pos = nn.Parameter(torch.zeros(n_tok, config.d_model))
            nn.init.normal_(self.pos, std=0.02)
        width = config.d_model if set_mode else max(config.d_model, config.hidden)
        self.features = _goal_features(layout, config)
        # State-token columns: the non-token groups plus the appended goal direction.
        extra = torch.arange(obs_dim, obs_dim + self.features.extra)
        self.register_buffer("state_cols", torch.cat([self.state_idx, extra]), persistent=False)
        self.state_embed = nn.Linear(len(self.state_cols), width)  # W0 (state token)
        self.ln0 = _norm(width, config.layer_norm)
        self.res = ResidualBlock(width, config.layer_norm) if config.residual else None
        ff = config.ff if set_mode else max(config.ff, 2 * width)
        self.attn = (TransformerBlock(width, config.heads, ff, config.layer_norm)
                     if config.attention else None)
        self.head = nn.Linear(width, n_actions)  # W5
        self.out_norm = nn.LayerNorm(n_actions) if config.output_norm else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        tok = self.state_embed(self.features(obs)[:, self.state_cols]).unsqueeze(1)  # (B, 1, W)
        parts, mask = [tok], None
        if self.ray_embed is not None:
            parts.append(self.ray_embed(obs[:, self.ray_idx]))  # (B, n_rays_tok, W)
        if self.guide_embed is not None:
            parts.append(self.guide_embed(obs[:, self.guide_idx]).unsqueeze(1))
        fixed = sum(p.shape[1] for p in parts)
        present = []  # per set token: whether it counts (its last value says present)
        for _, name in SET_GROUPS:
            embed = getattr(self, f"{name}_embed")
            if embed is not None:
                m = obs[:, getattr(self, f"{name}_idx")]  # (B, M, 8)
                parts.append(embed(m))
                present.append(m[..., -1] > 0.5)
        if present:
            always = torch.ones(obs.shape[0], fixed, dtype=torch.bool, device=obs.device)
            mask = torch.cat([always, *present], dim=1)  # (B, T): tokens that count
        if self.pos is not None:
            tok = torch.cat(parts, dim=1) + self.pos
        h = torch.relu(self.ln0(tok))  # (1)
        if self.res is not None:
            h = self.res(h)  # (2)-(5)
        if self.attn is not None:
            s = self.attn(h, mask)[:, 0]  # (6)-(14); read out the state token
        elif mask is None:
            s = h.mean(dim=1)  # w/o attention: pool the tokens so the rays still count
        else:
            w = mask.unsqueeze(-1).to(h.dtype)
            s = (h * w).sum(dim=1) / w.sum(dim=1)
        q = self.head(torch.relu(s))  # (15)-(16)
        return self.out_norm(q) if self.out_norm is not None else q  # (17)


def build_network(config: NetworkConfig, obs_dim: int,
                  layout: Mapping[str, slice] | None = None) -> nn.Module:
    """The Q-network ``config`` describes, for observations of length ``obs_dim``; it reads
    only the columns of ``layout``'s groups (all columns without a layout)."""
    if config.arch == "dqn":
        read = _read_columns(obs_dim, layout)
        return DQNNet(obs_dim, N_ACTIONS, config.hidden, config.layers,
                      _goal_features(layout, config),
                      None if bool(read.all()) else torch.arange(obs_dim)[read])
    return IDQNNet(obs_dim, layout, config)


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)
