"""Loading scenarios: TOML -> validated, frozen :class:`~ecodrive.scenario.model.Scenario`.

Every error raised here is a :class:`~ecodrive.errors.ScenarioError` that names the file, the key (a dotted path such as
``route.signals[2].green_s``) and the reason.
"""

from __future__ import annotations

import difflib
import itertools
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ecodrive.errors import ScenarioError
from ecodrive.scenario.model import (
    MAX_GRADE,
    MIN_INTERSECTION_SPACING_M,
    PERIOD_TOLERANCE_S,
    SIMULATION_STEP_S,
    Scenario,
)

_TYPE_WORDS = {
    "float_type": "must be a number",
    "int_type": "must be an integer",
    "string_type": "must be a string",
    "bool_type": "must be true or false",
    "list_type": "must be an array",
    "tuple_type": "must be an array of tables",
    "model_type": "must be a table",
    "dict_type": "must be a table",
    "missing": "required key missing",
}


def _key_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith("function-") or str(part) in ("float", "int", "str"):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _fields_at(loc: tuple[Any, ...]) -> list[str]:
    """The allowed keys of the table that holds ``loc[-1]`` (for a "did you mean")."""
    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return []
        ann = field.annotation
        args = getattr(ann, "__args__", None) or ()
        candidates = [ann, *args]
        nxt = None
        for c in candidates:
            inner = getattr(c, "__args__", None) or ()
            for cand in (c, *inner):
                if isinstance(cand, type) and issubclass(cand, BaseModel):
                    nxt = cand
                    break
            if nxt:
                break
        if nxt is None:
            return []
        model = nxt
    return [k for k in model.model_fields if k != "source"]


def _error_from_pydantic(file: str, err: ValidationError) -> ScenarioError:
    errors = sorted(err.errors(), key=lambda e: e["type"] != "extra_forbidden")
    first = errors[0]
    loc = tuple(first["loc"])
    key = _key_path(loc)
    etype = first["type"]
    if etype == "extra_forbidden":
        allowed = _fields_at(loc)
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        hint = (
            f"; did you mean '{close[0]}'?"
            if close
            else (f"; allowed: {', '.join(allowed)}" if allowed else "")
        )
        return ScenarioError(file, key, f"unknown key{hint}")
    reason = _TYPE_WORDS.get(etype) or first["msg"].removeprefix("Value error, ")
    if etype in _TYPE_WORDS and etype != "missing":
        reason += f" (got {type(first.get('input')).__name__} {first.get('input')!r})"
    elif etype not in _TYPE_WORDS and not isinstance(first.get("input"), dict | list | tuple):
        reason = reason.replace("Input should be", "must be") + f" (got {first.get('input')!r})"
    return ScenarioError(file, key, reason)


def _check_layout(file: str, sc: Scenario) -> None:
    """Cross-field checks pydantic cannot express per field."""
    length = sc.length_m
    elev = sc.route.start_elevation_m
    for i, seg in enumerate(sc.route.segments):
        end = elev if seg.end_elevation_m is None else seg.end_elevation_m
        grade = (end - elev) / seg.length_m
        if abs(grade) > MAX_GRADE:
            raise ScenarioError(
                file,
                f"route.segments[{i}].end_elevation_m",
                f"grade {100 * grade:.1f} % exceeds +-{100 * MAX_GRADE:.0f} %",
            )
        elev = end
    points: list[tuple[float, str]] = []
    for kind, items in (("signals", sc.route.signals), ("stop_signs", sc.route.stop_signs)):
        for i, item in enumerate(items):
            key = f"route.{kind}[{i}].position_m"
            if not 0 < item.position_m < length:
                raise ScenarioError(
                    file, key, f"{item.position_m:g} m is outside the route (0, {length:g}) m"
                )
            points.append((item.position_m, key))
    points.sort()
    for (p0, k0), (p1, k1) in itertools.pairwise(points):
        if p1 - p0 < MIN_INTERSECTION_SPACING_M:
            raise ScenarioError(
                file, k1, f"{p1:g} m is within {MIN_INTERSECTION_SPACING_M:g} m of {k0} at {p0:g} m"
            )
    ids = sc.signal_ids() + sc.stop_sign_ids()
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise ScenarioError(file, "route.signals/stop_signs id", f"duplicate id {sorted(dup)[0]!r}")
    if sc.ego.lane_index >= sc.route.lanes_per_direction:
        raise ScenarioError(
            file,
            "ego.lane_index",
            f"{sc.ego.lane_index} but the route has {sc.route.lanes_per_direction} lanes",
        )
    from ecodrive.vehicle.params import validate_overrides

    extra = dict(sc.vehicle.model_extra or {})
    problem = validate_overrides(sc.vehicle.preset, extra)
    if problem is not None:
        key, reason = problem
        raise ScenarioError(file, f"vehicle.{key}", reason)
    brake = float(extra.get("max_brake_decel_mps2", 8.0))
    if sc.controller.comfort_decel_mps2 > brake:
        raise ScenarioError(
            file,
            "controller.comfort_decel_mps2",
            f"{sc.controller.comfort_decel_mps2:g} m/s^2 exceeds the vehicle's brake limit {brake:g} m/s^2",
        )
    period = sc.controller.control_period_s
    if control_steps(period, SIMULATION_STEP_S) is None:
        raise ScenarioError(
            file,
            "controller.control_period_s",
            f"{period:g} s is not a whole number of simulation steps of {SIMULATION_STEP_S:g} s "
            f"(e.g. {SIMULATION_STEP_S:g}, {2 * SIMULATION_STEP_S:g}, {3 * SIMULATION_STEP_S:g} s)",
        )
    from ecodrive.vehicle.fuel import FUEL_MODELS

    if sc.controller.fuel_model not in FUEL_MODELS:
        close = difflib.get_close_matches(sc.controller.fuel_model, list(FUEL_MODELS), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else f"; known: {', '.join(FUEL_MODELS)}"
        raise ScenarioError(
            file, "controller.fuel_model", f"unknown fuel model {sc.controller.fuel_model!r}{hint}"
        )


def control_steps(control_period_s: float, step_length_s: float) -> int | None:
    """How many simulation steps of ``step_length_s`` make one control period (``None`` unless a whole number
    k >= 1 of them, within :data:`PERIOD_TOLERANCE_S`)."""
    if not (math.isfinite(control_period_s) and math.isfinite(step_length_s) and step_length_s > 0):
        return None
    k = round(control_period_s / step_length_s)
    if k < 1 or abs(control_period_s - k * step_length_s) > PERIOD_TOLERANCE_S:
        return None
    return k


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario table. Raises :class:`ScenarioError`."""
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "must be a table")
    if "source" in data:
        raise ScenarioError(source, "source", "unknown key")
    try:
        sc = Scenario.model_validate({**data, "source": source})
    except ValidationError as err:
        raise _error_from_pydantic(source, err) from None
    except RecursionError:
        raise ScenarioError(source, "(top level)", "tables or arrays nested too deep to check") from None
    _check_layout(source, sc)
    return sc


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with ecodrive."""
    folder = resources.files("ecodrive") / "scenarios"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name (e.g. ``"arlington"``) or a TOML file by path."""
    text: str
    path = Path(name_or_path)
    if path.suffix != ".toml" and str(name_or_path) in builtin_scenarios():
        res = resources.files("ecodrive") / "scenarios" / f"{name_or_path}.toml"
        source = f"<built-in {name_or_path}>"
        text = res.read_text(encoding="utf-8")
    else:
        source = str(name_or_path)
        if not path.is_file():
            known = ", ".join(builtin_scenarios())
            raise ScenarioError(
                source, "(file)", f"no such file and not a built-in scenario (built-in: {known})"
            )
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(source, "(file)", f"cannot read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "(toml)", f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(source, "(toml)", "tables or arrays nested too deep to read") from None
    if not data:
        raise ScenarioError(source, "(file)", "empty scenario: required keys name and [route] missing")
    return scenario_from_dict(data, source)
