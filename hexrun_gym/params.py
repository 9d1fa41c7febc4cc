"""What the envs and the research API share: the model parameters a call takes and the RK4 steps
it allows. A leaf of the package (it imports only the compiled module), so that ``envs`` and
``research`` do not import each other."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hexrun_gym import _hexrun


def as_params(params: _hexrun.ModelParams | Mapping[str, Any] | None) -> _hexrun.ModelParams:
    """The model parameters: None is the paper's gait (Table II, f = 0.5, φ0 = 0.175π, d_l = 0);
    a mapping overrides some of the paper gait's parameters."""
    if params is None:
        return _hexrun.ModelParams.paper()
    if isinstance(params, _hexrun.ModelParams):
        return params
    if isinstance(params, Mapping):
        # numpy bools as Python bools: a number refuses them (numpy's converts to 0.0 or 1.0).
        import numpy as np

        return _hexrun.ModelParams.paper().replace(
            **{k: bool(v) if isinstance(v, np.bool_) else v for k, v in params.items()}
        )
    raise TypeError(f"params must be a hexrun_gym.ModelParams, a dict of overrides or None, not {type(params)}")


def h_range() -> tuple[float, float, str]:
    """The RK4 steps the Python API takes (the env setting ``h``'s closed range, which the
    binding's ``Simulator``, fixed-point search and sweeps check too): (low, high, its text)."""
    entry = next(s for s in _hexrun.env_settings("flat") if s["name"] == "h")
    lo, hi = (float(x) for x in entry["range"].strip("[]").split(","))
    return lo, hi, entry["range"]
