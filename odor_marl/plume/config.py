"""Configuration of the filament plume world (Farrell et al. 2002, as pompy implements it).

Defaults are the paper's setting (Chen et al. 2022): its 40 m x 20 m area (the authors' code; the text
says 40 x 10), source at (5, 0), 1 m/s wind along +x, noise gain 5, and pompy's numbers for the rest
(puffs released at 10 per s with r^2 = 0.001 m^2 growing 0.001 m^2/s, centre-relative noise of 2 m/s
at 0.01 s steps, a 21 x 11 wind grid, k = 20 m^2/s, corner noise of bandwidth 0.2 and damping 0.1).
Where the paper and the authors' code are silent, the choice is ours and the field says so.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from odor_marl.checks import check_bool, check_choice, check_int, check_number, coerce_numbers

NOISE_INTEGRATIONS = ("dt", "sqrt_dt")
#: Coordinates and spans of the area stay within +-10 km (m).
AREA_LIMIT = 1e4

#: ``PlumeConfig.model`` of a plume bank: "bank:PATH".
BANK_PREFIX = "bank:"


def bank_folder(model: str) -> Path:
    """The folder a ``"bank:PATH"`` model string names."""
    if not model.startswith(BANK_PREFIX) or not model[len(BANK_PREFIX) :].strip():
        raise ValueError(f"plume model = {model!r}: a bank is named 'bank:PATH' with PATH its folder")
    return Path(model[len(BANK_PREFIX) :]).expanduser()



@dataclass(frozen=True)
class PlumeConfig:
    """Every number of the wind and puff model. Lengths in m, times in s, angles in rad.

    Model:
        model: which plume model a world runs (``odor_marl.plume.factory``): "filament" (this model, live),
            "recorded" (the same, recorded at reset and replayed while the seeds repeat), "bank:PATH" (the
            same, replayed from the plume bank in folder PATH: ``odor_marl.plume.bank``), "gaussian" (the
            analytic mean plume), a name given to ``register_plume``, or a class path "module:Class".

    Area and sources:
        x_min, x_max, y_min, y_max: the simulated rectangle; puffs leaving it are removed.
            The paper's text says 40 m x 10 m; the authors' code uses y in [-10, 10].
        sources: source positions ((x, y), ...) on the sensor plane z = 0; the paper has one at (5, 0).
        release_rate: mean puff release rate per source (puffs/s, Poisson): one value or one per source.
        puff_mol_amount: odour content Q of each puff (pompy's units, 8.3e8 in the authors' code).

    Puffs (pompy's PlumeModel):
        puff_init_r_sq: initial squared radius r^2 (m^2) of a released puff.
        puff_spread_rate: growth of r^2 (m^2/s).
        centre_rel_diff_scale: std (m/s) of the white-noise velocity of each puff relative to the plume
            centre line, per axis, *as defined at* ``centre_rel_diff_dt``; at another step dt it is scaled
            by sqrt(centre_rel_diff_dt / dt) so the implied diffusivity does not depend on dt.
        centre_rel_diff_dt: the step at which ``centre_rel_diff_scale`` holds (pompy's demos: 0.01 s).
        vertical_dispersion: puffs also random-walk in z (the sensors sit at z = 0), a main source of
            intermittency.
        max_puffs: cap on live puffs per world; release pauses while the cap is reached.

    Wind (pompy's WindModel):
        wind_speed, wind_direction: mean wind (m/s) and the direction it blows towards (rad from +x).
        wind_grid: (n_x, n_y) interior grid nodes spanning the area; a ghost ring surrounds them.
        wind_diffusivity: (k_x, k_y) in the PDE du/dt = -(u.grad)u + k_x/2 u_xx + k_y/2 u_yy (m^2/s).
        noise_gain, noise_damping, noise_bandwidth: the coloured noise of the 8 corner values (u and v at
            4 corners), a damped oscillator with natural frequency ``noise_bandwidth`` (rad/s).
        noise_integration: "dt" multiplies the white noise by dt (Farrell's original code), "sqrt_dt" by
            sqrt(dt) (pompy's default, Euler-Maruyama). At gain 5 the first swings the wind direction by
            ~7 deg (std), the second by ~80 deg. The paper's choice is unknown; we default to "dt" because
            the paper calls the wind meandering and starts its robots 20 m downwind on the plume axis, which
            an 80-degree swing would rarely reach (see README).
        noise_dt: step of the coloured-noise integrator. With "dt" the noise amplitude scales with
            sqrt(noise_dt), so it is part of the model's definition (pompy's demos: 0.01 s).

    Time stepping (ours; the validation against pompy bounds them):
        wind_dt: explicit Euler step of the wind PDE; must satisfy the diffusion stability limit.
        puff_dt: step of the puff transport; ``advance(duration)`` needs a whole number of them.
        warmup_time: a reset runs the model this long so an episode starts in a developed plume (puffs
            need ~35 s to cross the paper's area at 1 m/s); the corner noise starts in its stationary
            distribution, so the wind needs no spin-up of its own.

    Sensing:
        sensor_scale: readings per model unit. 1e-9 maps pompy-style concentrations (Q = 8.3e8) to the
            O(1-20) readings implied by the authors' state bounds C in [0, 20], dC in [-20, 20];
            the authors' own factor is unknown, so this one is ours.
        conc_cutoff: if set, puffs farther than ``conc_cutoff`` puff radii from a query point are skipped
            (relative error per puff below exp(-conc_cutoff^2 / 2)); None gives the exact sum.
    """

    model: str = "filament"
    x_min: float = 0.0
    x_max: float = 40.0
    y_min: float = -10.0
    y_max: float = 10.0
    sources: tuple[tuple[float, float], ...] = ((5.0, 0.0),)
    release_rate: float | tuple[float, ...] = 10.0
    puff_mol_amount: float = 8.3e8
    puff_init_r_sq: float = 0.001
    puff_spread_rate: float = 0.001
    centre_rel_diff_scale: float = 2.0
    centre_rel_diff_dt: float = 0.01
    vertical_dispersion: bool = True
    max_puffs: int = 1000
    wind_speed: float = 1.0
    wind_direction: float = 0.0
    wind_grid: tuple[int, int] = (21, 11)
    wind_diffusivity: tuple[float, float] = (20.0, 20.0)
    noise_gain: float = 5.0
    noise_damping: float = 0.1
    noise_bandwidth: float = 0.2
    noise_integration: str = "dt"
    noise_dt: float = 0.01
    wind_dt: float = 0.05
    puff_dt: float = 0.2
    warmup_time: float = 45.0
    sensor_scale: float = 1e-9
    conc_cutoff: float | None = None
    _rates: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        coerce_numbers(self)
        # Lists from JSON/YAML become tuples, so configs stay hashable and compare by value.
        try:
            object.__setattr__(self, "sources", tuple(tuple(float(c) for c in s) for s in self.sources))
            object.__setattr__(self, "wind_grid", tuple(self.wind_grid))
            object.__setattr__(self, "wind_diffusivity", tuple(float(k) for k in self.wind_diffusivity))
        except TypeError as err:
            raise ValueError(f"sources, wind_grid and wind_diffusivity must be sequences: {err}") from None
        if not isinstance(self.model, str) or not self.model:
            raise ValueError(f"model must be a plume model name or a 'module:Class' path, got {self.model!r}")
        if isinstance(self.release_rate, list):
            object.__setattr__(self, "release_rate", tuple(self.release_rate))
        self._check_area_and_puffs()
        self._check_wind_and_steps()

    def _check_area_and_puffs(self) -> None:
        for name in ("x_min", "y_min"):
            check_number(name, getattr(self, name), -AREA_LIMIT, AREA_LIMIT)
        check_number("x_max", self.x_max, self.x_min, min(self.x_min + AREA_LIMIT, AREA_LIMIT), low_open=True)
        check_number("y_max", self.y_max, self.y_min, min(self.y_min + AREA_LIMIT, AREA_LIMIT), low_open=True)
        if len(self.sources) < 1:
            raise ValueError("sources must hold at least one (x, y) position")
        for k, src in enumerate(self.sources):
            if len(src) != 2:
                raise ValueError(f"sources[{k}] must be an (x, y) pair, got {src!r}")
            check_number(f"sources[{k}].x", src[0], self.x_min, self.x_max, low_open=True, high_open=True)
            check_number(f"sources[{k}].y", src[1], self.y_min, self.y_max, low_open=True, high_open=True)
        rates = self.release_rate if isinstance(self.release_rate, tuple) else (self.release_rate,) * len(self.sources)
        if len(rates) != len(self.sources):
            raise ValueError(f"release_rate must be one value or {len(self.sources)} (one per source), got {rates!r}")
        object.__setattr__(
            self, "_rates", tuple(check_number(f"release_rate[{k}]", r, 0.0, 1000.0) for k, r in enumerate(rates))
        )
        check_number("puff_mol_amount", self.puff_mol_amount, 0.0, 1e20, low_open=True)
        check_number("puff_init_r_sq", self.puff_init_r_sq, 1e-8, 1e4)
        check_number("puff_spread_rate", self.puff_spread_rate, 0.0, 1e3)
        check_number("centre_rel_diff_scale", self.centre_rel_diff_scale, 0.0, 100.0)
        check_number("centre_rel_diff_dt", self.centre_rel_diff_dt, 0.0, 10.0, low_open=True)
        check_bool("vertical_dispersion", self.vertical_dispersion)
        check_int("max_puffs", self.max_puffs, 1, 100_000)
        check_number("sensor_scale", self.sensor_scale, 0.0, 1e6, low_open=True)
        if self.conc_cutoff is not None:
            check_number("conc_cutoff", self.conc_cutoff, 0.0, 100.0, low_open=True)

    def _check_wind_and_steps(self) -> None:
        check_number("wind_speed", self.wind_speed, 0.0, 50.0)
        check_number("wind_direction", self.wind_direction, -2 * math.pi, 2 * math.pi)
        if len(self.wind_grid) != 2:
            raise ValueError(f"wind_grid must be (n_x, n_y), got {self.wind_grid!r}")
        check_int("wind_grid[0]", self.wind_grid[0], 2, 500)
        check_int("wind_grid[1]", self.wind_grid[1], 2, 500)
        if len(self.wind_diffusivity) != 2:
            raise ValueError(f"wind_diffusivity must be (k_x, k_y), got {self.wind_diffusivity!r}")
        check_number("wind_diffusivity[0]", self.wind_diffusivity[0], 0.0, 1e4)
        check_number("wind_diffusivity[1]", self.wind_diffusivity[1], 0.0, 1e4)
        check_number("noise_gain", self.noise_gain, 0.0, 1e3)
        check_number("noise_damping", self.noise_damping, 1e-3, 10.0)
        check_number("noise_bandwidth", self.noise_bandwidth, 1e-3, 10.0)
        check_choice("noise_integration", self.noise_integration, NOISE_INTEGRATIONS)
        # Euler steps of the oscillator are stable only for noise_dt < 2 * damping / bandwidth.
        stable = 2 * self.noise_damping / self.noise_bandwidth
        check_number("noise_dt", self.noise_dt, 0.0, min(1.0, stable), low_open=True, high_open=stable <= 1.0)
        limit = self.wind_dt_limit
        if not self.wind_dt <= limit:
            raise ValueError(f"wind_dt = {self.wind_dt!r} is outside the allowed range (0, {limit:.4g}]: the explicit "
                             "wind scheme is stable only below its diffusion and advection limits (wind_speed, "
                             "noise_gain and wind_diffusivity set them; see PlumeConfig.wind_dt_limit)")  # fmt: skip
        check_number("wind_dt", self.wind_dt, 0.0, limit, low_open=True)
        steps("wind_dt", self.wind_dt, "noise_dt", self.noise_dt)
        check_number("puff_dt", self.puff_dt, 1e-3, 10.0)
        steps("puff_dt", self.puff_dt, "wind_dt", self.wind_dt)
        check_number("warmup_time", self.warmup_time, 0.0, 1e4)
        steps("warmup_time", self.warmup_time, "puff_dt", self.puff_dt)

    @property
    def rates(self) -> tuple[float, ...]:
        """Release rate of each source (puffs/s)."""
        return self._rates

    @property
    def n_sources(self) -> int:
        return len(self.sources)

    @property
    def grid_spacing(self) -> tuple[float, float]:
        """(dx, dy) of the wind grid (m)."""
        return (
            (self.x_max - self.x_min) / (self.wind_grid[0] - 1),
            (self.y_max - self.y_min) / (self.wind_grid[1] - 1),
        )

    def noise_recursion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The corner noise's Euler recursion s <- M s + g n on s = (x, x'): M, g and the stationary
        covariance P = M P M^T + g g^T (``ColouredNoise``)."""
        w, zeta, h = self.noise_bandwidth, self.noise_damping, self.noise_dt
        m = np.eye(2) + h * np.array([[0.0, 1.0], [-(w**2), -2.0 * zeta * w]])
        g = np.array([0.0, self.noise_gain * w**2 * (h if self.noise_integration == "dt" else np.sqrt(h))])
        return m, g, solve_discrete_lyapunov(m, np.outer(g, g))

    @property
    def max_wind_speed(self) -> float:
        """A bound on the wind speed the field reaches (m/s): the mean plus 4 stationary stds of the corner noise."""
        return self.wind_speed + 4.0 * float(np.sqrt(self.noise_recursion()[2][0, 0]))

    @property
    def wind_dt_limit(self) -> float:
        """Largest stable explicit step of the wind PDE (centred differences, explicit Euler): the diffusion
        limit k/2 dt (1/dx^2 + 1/dy^2) <= 1/2 and the advection limit U^2 dt <= 2 (k/2) of the same scheme
        (von Neumann), with U = ``max_wind_speed`` and the smaller diffusivity."""
        dx, dy = self.grid_spacing
        rate = 0.5 * (self.wind_diffusivity[0] / dx**2 + self.wind_diffusivity[1] / dy**2)
        diffusion = math.inf if rate == 0 else 0.5 / rate
        u = self.max_wind_speed
        advection = math.inf if u**2 == 0 else min(self.wind_diffusivity) / u**2  # u**2 underflows for u < 1e-162
        return min(diffusion, advection)

    def to_dict(self) -> dict:
        """Plain-data view (JSON/YAML friendly) that ``PlumeConfig(**d)`` accepts back."""
        return json.loads(json.dumps({f.name: getattr(self, f.name) for f in fields(self) if f.init}))


def steps(field_name: str, duration: float, step_name: str, step: float) -> int:
    """Whole number of ``step`` in ``duration``, or ``ValueError`` naming both fields."""
    n = round(duration / step)
    if n < 0 or abs(n * step - duration) > 1e-9 * max(1.0, duration):
        raise ValueError(f"{field_name} = {duration!r} must be a non-negative multiple of {step_name} = {step!r}")
    return n
