"""The learned rule base in physical units: what a person reads off a fuzzy controller."""

from __future__ import annotations

import numpy as np
import torch

from mcofis.model import MCOTSK


def rule_table(actor: MCOTSK) -> list[dict]:
    """Per rule: the membership centre and width of each input in raw units, the consequent
    b_0 + sum_m b_m x_m rewritten in raw inputs, and its output weights omega_{p, n} (MCOTSK consequent)."""
    cfg = actor.config
    mean, std = actor.input_mean.numpy(), actor.input_std.numpy()
    centres = actor.centres.detach().numpy() * std + mean
    widths = np.abs(actor.widths.detach().numpy()) * std
    b = actor.consequent.detach().numpy()
    rows = []
    for n in range(cfg.n_rules):
        # b0 + sum_m b_m (x_m - mean_m) / std_m = (b0 - sum_m b_m mean_m / std_m) + sum_m (b_m / std_m) x_m
        coef = b[n, ..., 1:] / std
        const = b[n, ..., 0] - (b[n, ..., 1:] * mean / std).sum(-1)
        row = {
            "rule": n,
            "centre": dict(zip(cfg.input_names, centres[n].tolist(), strict=True)),
            "width": dict(zip(cfg.input_names, widths[n].tolist(), strict=True)),
            "consequent": {
                "const": const.tolist(),
                **{k: coef[..., m].tolist() for m, k in enumerate(cfg.input_names)},
            },
        }
        if actor.omega is not None:
            row["omega"] = dict(zip(cfg.output_names, actor.omega.detach().numpy()[:, n].tolist(), strict=True))
        rows.append(row)
    return rows


def _physical(actor: MCOTSK, x: torch.Tensor) -> np.ndarray:
    """``actor.physical(x)`` as numpy, read in eval mode (no DropRule) without gradients; the actor's mode restored."""
    was_training = actor.training
    actor.eval()
    with torch.no_grad():
        out = actor.physical(x).numpy()
    actor.train(was_training)
    return out


def format_rules(actor: MCOTSK) -> str:
    """The rule base as text: IF C_t is about c (+-w) AND ... THEN y = ...; weights per output.

    Also the action each rule alone produces at its own centre (physical units), the quickest way to
    read what a rule does."""
    cfg = actor.config
    lines = [f"MCOTSK: {cfg.n_rules} rules, inputs {list(cfg.input_names)}, outputs {list(cfg.output_names)} "
             f"(firing={cfg.firing}, consequent={cfg.consequent}, layer_norm={cfg.layer_norm})"]  # fmt: skip
    centres = torch.as_tensor([[r["centre"][k] for k in cfg.input_names] for r in rule_table(actor)])
    at_centre = _physical(actor, centres)
    for row, act in zip(rule_table(actor), at_centre, strict=True):
        cond = " AND ".join(f"{k} is about {row['centre'][k]:.3g} (+-{row['width'][k]:.2g})" for k in cfg.input_names)
        cons = row["consequent"]
        if cfg.consequent == "mcotsk":
            poly = f"{cons['const']:+.3g}" + "".join(f" {cons[k]:+.3g} {k}" for k in cfg.input_names)
            weights = ", ".join(f"{k} {w:+.2f}" for k, w in row["omega"].items())
            then = f"y = {poly}; weights {weights}"
        else:
            then = "; ".join(
                f"{p} = {cons['const'][j]:+.3g}" + "".join(f" {cons[k][j]:+.3g} {k}" for k in cfg.input_names)
                for j, p in enumerate(cfg.output_names)
            )
        here = ", ".join(f"{p} {v:.2f}" for p, v in zip(cfg.output_names, act, strict=True))
        lines.append(f"R{row['rule']:<2d} IF {cond}\n     THEN {then}\n     (the model at this centre: {here})")
    return "\n".join(lines)


#: What ``loss_response`` sweeps: the seconds since the plume was lost and the crosswind travel since then.
LOSS_TIMES = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
LOSS_TRAVEL = (-8.0, -4.0, -2.0, 0.0, 2.0, 4.0, 8.0)


def loss_response(actor: MCOTSK, heading_sides: tuple[float, ...] = (1.0, -1.0)) -> str | None:
    """What a memory actor (``wind`` action model, memory inputs) does once it has lost the plume: its heading
    offset from upwind (degrees, + = left) and step (m) against the seconds since the last detection (rows)
    and its crosswind travel since then (columns, m, + = left), no reading now, heading to the left (or the
    right) of upwind. None for an actor without those inputs."""
    cfg = actor.config
    names = list(cfg.input_names)
    if cfg.action_model != "wind" or not {"t_since", "travel_cross", "sin_rel"} <= set(names):
        return None
    lines = []
    for side in heading_sides:
        x = np.zeros((len(LOSS_TIMES), len(LOSS_TRAVEL), len(names)), np.float32)
        x[..., names.index("t_since")] = np.array(LOSS_TIMES)[:, None]
        x[..., names.index("travel_cross")] = np.array(LOSS_TRAVEL)[None, :]
        x[..., names.index("sin_rel")] = side
        if "cos_rel" in names:
            x[..., names.index("cos_rel")] = np.sqrt(1 - side**2)
        act = _physical(actor, torch.from_numpy(x))
        where = "left" if side > 0 else "right"
        lines.append(f"No reading, heading {abs(np.degrees(np.arcsin(side))):.0f} deg to the {where} of upwind: "
                     "heading offset from upwind in deg (step in m) by seconds since the last detection (rows) and "
                     "crosswind travel since then in m (columns, + = left)")  # fmt: skip
        lines.append("| t since (s) | " + " | ".join(f"{d:+g} m" for d in LOSS_TRAVEL) + " |")
        lines.append("|---" * (len(LOSS_TRAVEL) + 1) + "|")
        for i, t in enumerate(LOSS_TIMES):
            cells = [f"{np.degrees(act[i, j, 0]):+.0f} ({act[i, j, 1]:.2f})" for j in range(len(LOSS_TRAVEL))]
            lines.append(f"| {t:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def belief_response(actor: MCOTSK, situations: dict[str, np.ndarray], belief_names: tuple[str, ...],
                    hit_reading: float, quiet_for: float) -> str | None:  # fmt: skip
    """What an actor that reads the belief (``direct`` actions on ``belief_names`` and others) does on hand-made
    beliefs: per situation (``odor_marl.world.belief.situations``: name -> the belief's numbers), its turn
    (degrees, + = left) and step (m) with no reading for ``quiet_for`` s (``t_since``) and with a hit now
    (reading ``hit_reading``, ``t_since`` 0); every other input 0. None for an actor without those inputs."""
    cfg = actor.config
    names = list(cfg.input_names)
    if cfg.action_model != "direct" or not set(belief_names) <= set(names):
        return None
    x = np.zeros((2, len(situations), len(names)), np.float32)
    for j, features in enumerate(situations.values()):
        x[:, j, [names.index(k) for k in belief_names]] = features
    if "C_t" in names:
        x[1, :, names.index("C_t")] = hit_reading
    if "t_since" in names:
        x[0, :, names.index("t_since")] = quiet_for
    act = _physical(actor, torch.from_numpy(x))
    others = [k for k in names if k not in belief_names and k not in ("C_t", "t_since")]
    rest = f"; {', '.join(others)} at 0" if others else ""
    lines = [f"On hand-made beliefs (robot facing upwind{rest}): turn in deg "
             f"(+ = left) and step in m, with no reading for {quiet_for:g} s and with a hit now "
             f"(C_t = {hit_reading:g})",
             "| belief | entropy (bits) | mean along, left (m) | spread (m) | mass ahead, left, behind, right | "
             "no reading | a hit now |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    at = {k: belief_names.index(k) for k in belief_names}
    for j, (name, f) in enumerate(situations.items()):
        mass = ", ".join(f"{f[at[k]]:.2f}" for k in ("mass_ahead", "mass_left", "mass_behind", "mass_right"))
        quiet, hit = (f"{np.degrees(a[j, 0]):+.0f} deg, {a[j, 1]:.2f} m" for a in act)
        mean = f"{f[at['belief_along']]:+.1f}, {f[at['belief_left']]:+.1f}"
        lines.append(f"| {name} | {f[at['belief_entropy']]:.1f} | {mean} | {f[at['belief_spread']]:.1f} | {mass} | "
                     f"{quiet} | {hit} |")  # fmt: skip
    return "\n".join(lines)
