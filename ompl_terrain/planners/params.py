"""OMPL planner parameters by name: set a scenario's ``[planners.NAME]`` values on an
allocated planner, through whichever route the 2.0.1 wheel's bindings offer, and list the
names a planner accepts."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import ompl.base as ob

from ompl_terrain.errors import ProblemError

_BASE_SETTERS = {name for name in dir(ob.Planner) if name.startswith("set")}


def _snake(camel: str) -> str:
    out = []
    for ch in camel:
        if ch.isupper() and out:
            out.append("_")
        out.append(ch.lower())
    return "".join(out)


def _camel_setter(name: str) -> str:
    return "set" + "".join(part[:1].upper() + part[1:] for part in name.split("_"))


def _is_python_planner(planner: ob.Planner) -> bool:
    return type(planner).__module__.split(".")[0] != "ompl"


def _param_set(planner: ob.Planner) -> ob.ParamSet | None:
    """The planner's OMPL parameter set, or None where the wheel cannot convert it."""
    try:
        return planner.params()
    except TypeError:  # the 2.0.1 wheel cannot convert ob::ParamSet
        return None


def _settable_params(planner: ob.Planner) -> list[str]:
    names = {_snake(m[3:]) for m in dir(planner)
             if m.startswith("set") and len(m) > 3 and m not in _BASE_SETTERS}
    if _is_python_planner(planner):
        names |= {k for k, v in vars(planner).items()
                  if not k.startswith("_") and not callable(v)}
    ps = _param_set(planner)
    if ps is not None:
        try:
            names |= set(ps.getParamNames())
        except Exception:
            pass
    return sorted(names)


def _declared_params(planner: ob.Planner) -> list[str]:
    try:
        text = planner.printSettings()
    except Exception:
        return []
    if not isinstance(text, str):
        return []
    return [line.split("=", 1)[0].strip() for line in text.splitlines() if "=" in line]


def apply_planner_params(planner: ob.Planner, planner_params: Mapping[str, Any] | None,
                         planner_name: str = "") -> dict[str, Any]:
    """Set parameters on an allocated planner; unknown names raise, listing the allowed ones.

    Routes, in order: OMPL's ``params().setParam(name, str(value))`` (not convertible in the
    2.0.1 wheel); a Python planner's ``set_params(**{name: value})`` method; a bound setter
    ``set<CamelCase>`` (e.g. ``goal_bias`` -> ``RRT.setGoalBias``); a public attribute of a
    Python ``ob.Planner`` subclass.
    """
    if not planner_params:
        return {}
    if not isinstance(planner_params, Mapping):
        raise ProblemError(f"planner_params must be a mapping name -> value, "
                           f"got {type(planner_params).__name__}")
    label = planner_name or planner.getName()
    applied: dict[str, Any] = {}
    ps = _param_set(planner)
    for name, value in planner_params.items():
        if not isinstance(name, str) or not name:
            raise ProblemError(f"planner parameter names must be strings, got {name!r}")
        if ps is not None and ps.hasParam(name):
            if not ps.setParam(name, str(value)):
                raise ProblemError(f"planner {label!r}: invalid value {value!r} for {name!r}")
            applied[name] = value
            continue
        if _is_python_planner(planner) and callable(getattr(planner, "set_params", None)):
            planner.set_params(**{name: value})  # raises its own error for unknown names
            applied[name] = value
            continue
        setter = _camel_setter(name)
        if setter not in _BASE_SETTERS and hasattr(planner, setter):
            try:
                getattr(planner, setter)(value)
            except TypeError as exc:
                raise ProblemError(f"planner {label!r}: invalid value {value!r} for "
                                   f"{name!r}: {exc}") from exc
            applied[name] = value
            continue
        if _is_python_planner(planner) and not name.startswith("_") and \
                hasattr(planner, name) and not callable(getattr(planner, name)):
            setattr(planner, name, value)
            applied[name] = value
            continue
        allowed = _settable_params(planner)
        declared = [d for d in _declared_params(planner) if d not in allowed]
        msg = f"planner {label!r} has no settable parameter {name!r}; allowed: " + \
            (", ".join(allowed) if allowed else "none")
        if declared:
            msg += (f" (declared in OMPL but not settable through this wheel's bindings: "
                    f"{', '.join(declared)})")
        raise ProblemError(msg)
    return applied
