"""The rig's TOML configuration: channels, scaling, limits; load, validate, write back."""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import asdict, dataclass, field, fields
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import tomli_w

from controllers import MODEL_PARAMS, PAPER_MODEL, PAPER_TS, SOPDTModel

from ..checks import read_toml
from ..errors import ConfigError
from ..hardware import ADC_RANGE_V, POT_SUPPLY_V, pot_offset_deg, pot_scale_deg_per_v
from ..outputs import replacing
from ..pressure import P0_MPA, P_MAX_MPA

__all__ = ["RigConfig", "LoopConfig", "SensorConfig", "CalibrationConfig", "ValveConfig",
           "SafetyConfig", "LogConfig", "load_config", "parse_config", "validate",
           "dump_config", "write_calibration", "PACING_MODES", "SAFE_STATES", "TERMINALS",
           "VALVE_COMMAND_RANGE_V", "MAX_LATE_S"]

#: Ways the loop can be paced (docs/rig.md, "Pacing").
PACING_MODES = ("auto", "hardware", "software")
#: Safe states the safety layer vents to: both muscles at P0, or both empty.
SAFE_STATES = ("p0", "zero")
#: NI-DAQmx terminal configurations accepted for analog inputs
#: (names of ``nidaqmx.constants.TerminalConfiguration``).
TERMINALS = ("DEFAULT", "DIFF", "RSE", "NRSE", "PSEUDO_DIFF")
#: Voltage window every analog output command is kept inside [V]: the ITV20x0's
#: voltage-input models take 0-5 V or 0-10 V (SMC ITV catalogue), and the
#: cDAQ AO modules (NI 9263/9264) span +-10 V, so 0-10 V is the widest safe window.
VALVE_COMMAND_RANGE_V = (0.0, 10.0)
#: The most ``[loop].max_late_s`` may be [s]: a period that late means the angle went
#: unread and the valves held their last command that long, the limit a user's
#: controller step gets on the rig twice over.
MAX_LATE_S = 1.0


@dataclass(frozen=True)
class LoopConfig:
    """Sampling and pacing.

    ``ts_s`` [s] (Section 4.1: 5 ms); ``pacing`` one of :data:`PACING_MODES`;
    a period that ends more than ``overrun_tolerance_s`` [s] after its deadline is an
    overrun, and ``max_consecutive_overruns`` of them in a row (a period missed whole
    counts as one) stop the run, as does one period that ends more than ``max_late_s``
    [s] late (at most :data:`MAX_LATE_S`).
    """

    ts_s: float = PAPER_TS
    pacing: str = "auto"
    overrun_tolerance_s: float = 0.5 * PAPER_TS
    max_consecutive_overruns: int = 5
    max_late_s: float = 0.1


@dataclass(frozen=True)
class SensorConfig:
    """The angle potentiometer on an analog input.

    ``range_v`` is the input range given to DAQmx [V]; a reading outside
    ``valid_v`` [V] (a broken wiper or supply wire reads 0 V or the supply) is a
    sensor fault.
    """

    channel: str = "cDAQ1Mod1/ai0"
    terminal: str = "DIFF"
    range_v: tuple[float, float] = (-ADC_RANGE_V, ADC_RANGE_V)
    valid_v: tuple[float, float] = (0.1, POT_SUPPLY_V - 0.1)


@dataclass(frozen=True)
class CalibrationConfig:
    """``angle [deg] = scale_deg_per_v * v + offset_deg``, written by ``pamsim rig calibrate``."""

    scale_deg_per_v: float = field(default_factory=pot_scale_deg_per_v)
    offset_deg: float = field(default_factory=pot_offset_deg)
    calibrated: bool = False
    calibrated_utc: str = ""

    def angle(self, volts: float) -> float:
        return self.scale_deg_per_v * volts + self.offset_deg


@dataclass(frozen=True)
class ValveConfig:
    """The two proportional pressure regulators.

    Command: ``v = command_range_v[0] + p / full_scale_mpa * span`` [V].
    Monitor (optional, ``""`` = not wired): ``p = (v - monitor_range_v[0]) /
    span * full_scale_mpa`` [MPa].
    """

    full_scale_mpa: float = P_MAX_MPA
    command_range_v: tuple[float, float] = (0.0, 10.0)
    anterior_ao: str = "cDAQ1Mod2/ao0"
    posterior_ao: str = "cDAQ1Mod2/ao1"
    anterior_monitor_ai: str = ""
    posterior_monitor_ai: str = ""
    monitor_range_v: tuple[float, float] = (1.0, 5.0)
    monitor_terminal: str = "DIFF"

    @property
    def monitored(self) -> bool:
        return bool(self.anterior_monitor_ai or self.posterior_monitor_ai)

    def volts(self, p_mpa: float) -> float:
        """Command voltage for a pressure [MPa] -> [V], clipped to the command range.

        Non-finite pressures give the range's low end (the valve exhausts).
        """
        lo, hi = self.command_range_v
        if not math.isfinite(p_mpa):
            return lo
        v = lo + p_mpa / self.full_scale_mpa * (hi - lo)
        return min(max(v, lo), hi)

    def monitor_mpa(self, volts: float) -> float:
        lo, hi = self.monitor_range_v
        return (volts - lo) / (hi - lo) * self.full_scale_mpa


@dataclass(frozen=True)
class SafetyConfig:
    """Limits the safety layer enforces (:mod:`pamsim.rig.safety`)."""

    p0_mpa: float = P0_MPA
    p_max_mpa: float = P_MAX_MPA
    rate_limit_mpa_per_s: float = 10.0
    angle_limits_deg: tuple[float, float] = (-30.0, 40.0)
    safe_state: str = "p0"

    @property
    def safe_pressures(self) -> tuple[float, float]:
        p = self.p0_mpa if self.safe_state == "p0" else 0.0
        return (p, p)


@dataclass(frozen=True)
class LogConfig:
    """Crash-safe CSV log: flushed every ``flush_interval_s`` [s], optionally fsynced."""

    flush_interval_s: float = 0.25
    fsync: bool = False


@dataclass(frozen=True)
class RigConfig:
    """Everything ``pamsim rig`` needs, one section per concern."""

    loop: LoopConfig = field(default_factory=LoopConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    valves: ValveConfig = field(default_factory=ValveConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    log: LogConfig = field(default_factory=LogConfig)
    model: SOPDTModel = PAPER_MODEL
    source: str = ""

    @property
    def ts(self) -> float:
        return self.loop.ts_s

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in ("loop", "sensor", "calibration", "valves", "safety", "log"):
            section = asdict(getattr(self, name))
            out[name] = {k: list(v) if isinstance(v, tuple) else v for k, v in section.items()}
        out["model"] = self.model.as_dict()
        return out


_SECTIONS = {"loop": LoopConfig, "sensor": SensorConfig, "calibration": CalibrationConfig,
             "valves": ValveConfig, "safety": SafetyConfig, "log": LogConfig}
_MODEL_KEYS = MODEL_PARAMS


def _pair(where: str, value: Any, problems: list[str]) -> tuple[float, float] | None:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        problems.append(f"{where}: expected [low, high] numbers, got {value!r}")
        return None
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        problems.append(f"{where}: expected finite low < high, got {value!r}")
        return None
    return (lo, hi)


def _section(name: str, cls, data: Any, problems: list[str]):
    if data is None:
        return cls()
    if not isinstance(data, dict):
        problems.append(f"[{name}]: expected a table, got {type(data).__name__}")
        return cls()
    defaults = cls()
    kwargs: dict[str, Any] = {}
    known = {f.name: f for f in fields(cls)}
    for key, value in data.items():
        where = f"[{name}].{key}"
        if key not in known:
            problems.append(f"{where}: unknown key (known: {', '.join(known)})")
            continue
        default = getattr(defaults, key)
        if isinstance(default, tuple):
            pair = _pair(where, value, problems)
            if pair is not None:
                kwargs[key] = pair
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                problems.append(f"{where}: expected true or false, got {value!r}")
            else:
                kwargs[key] = value
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                problems.append(f"{where}: expected an integer, got {value!r}")
            else:
                kwargs[key] = value
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                problems.append(f"{where}: expected a number, got {value!r}")
            elif not math.isfinite(value):
                problems.append(f"{where}: expected a finite number, got {value!r}")
            else:
                kwargs[key] = float(value)
        elif isinstance(default, str):
            if not isinstance(value, str):
                problems.append(f"{where}: expected a string, got {value!r}")
            else:
                kwargs[key] = value
    return cls(**kwargs)


def validate(cfg: RigConfig) -> list[str]:
    """Problems with a parsed configuration, each naming its key; empty if none."""
    p: list[str] = []
    lp, sn, vl, sf, lg = cfg.loop, cfg.sensor, cfg.valves, cfg.safety, cfg.log
    if not lp.ts_s > 0:
        p.append(f"[loop].ts_s: must be > 0 s, got {lp.ts_s!r}")
    if not math.isclose(lp.ts_s, cfg.model.ts, rel_tol=1e-9):
        p.append(f"[loop].ts_s={lp.ts_s!r} s does not match the design model's ts="
                 f"{cfg.model.ts!r} s")
    if lp.pacing not in PACING_MODES:
        p.append(f"[loop].pacing: expected one of {PACING_MODES}, got {lp.pacing!r}")
    if not 0 < lp.overrun_tolerance_s <= lp.ts_s:
        p.append(f"[loop].overrun_tolerance_s: must be in (0, ts_s={lp.ts_s}] s, got "
                 f"{lp.overrun_tolerance_s!r}")
    if not lp.overrun_tolerance_s < lp.max_late_s <= MAX_LATE_S:
        p.append(f"[loop].max_late_s: must be more than overrun_tolerance_s="
                 f"{lp.overrun_tolerance_s} s and at most {MAX_LATE_S:g} s, got "
                 f"{lp.max_late_s!r}")
    if lp.max_consecutive_overruns < 1:
        p.append(f"[loop].max_consecutive_overruns: must be >= 1, got "
                 f"{lp.max_consecutive_overruns!r}")
    for where, term in (("[sensor].terminal", sn.terminal),
                        ("[valves].monitor_terminal", vl.monitor_terminal)):
        if term not in TERMINALS:
            p.append(f"{where}: expected one of {TERMINALS}, got {term!r}")
    if not sn.channel:
        p.append("[sensor].channel: must name a physical channel, e.g. 'cDAQ1Mod1/ai0'")
    if not (sn.range_v[0] <= sn.valid_v[0] and sn.valid_v[1] <= sn.range_v[1]):
        p.append(f"[sensor].valid_v={list(sn.valid_v)} V must lie inside range_v="
                 f"{list(sn.range_v)} V")
    cal = cfg.calibration
    if cal.scale_deg_per_v == 0.0:
        p.append("[calibration].scale_deg_per_v: must not be 0")
    lo_v, hi_v = VALVE_COMMAND_RANGE_V
    if not (lo_v <= vl.command_range_v[0] and vl.command_range_v[1] <= hi_v):
        p.append(f"[valves].command_range_v={list(vl.command_range_v)} V must lie inside "
                 f"{list(VALVE_COMMAND_RANGE_V)} V")
    if not vl.full_scale_mpa > 0:
        p.append(f"[valves].full_scale_mpa: must be > 0, got {vl.full_scale_mpa!r}")
    if not vl.anterior_ao or not vl.posterior_ao:
        p.append("[valves].anterior_ao and posterior_ao: both must name an AO channel")
    elif vl.anterior_ao == vl.posterior_ao:
        p.append(f"[valves]: anterior_ao and posterior_ao are the same channel "
                 f"{vl.anterior_ao!r}")
    if not 0 < sf.p_max_mpa <= vl.full_scale_mpa:
        p.append(f"[safety].p_max_mpa: must be in (0, full_scale_mpa={vl.full_scale_mpa}] "
                 f"MPa, got {sf.p_max_mpa!r}")
    if not 0 <= sf.p0_mpa <= sf.p_max_mpa:
        p.append(f"[safety].p0_mpa: must be in [0, p_max_mpa={sf.p_max_mpa}] MPa, got "
                 f"{sf.p0_mpa!r}")
    if not sf.rate_limit_mpa_per_s > 0:
        p.append(f"[safety].rate_limit_mpa_per_s: must be > 0, got "
                 f"{sf.rate_limit_mpa_per_s!r}")
    if sf.safe_state not in SAFE_STATES:
        p.append(f"[safety].safe_state: expected one of {SAFE_STATES}, got {sf.safe_state!r}")
    if not lg.flush_interval_s > 0 or lg.flush_interval_s > 1.0:
        p.append(f"[log].flush_interval_s: must be in (0, 1] s so a crash loses at most one "
                 f"second, got {lg.flush_interval_s!r}")
    return p


def _model_problems(model: SOPDTModel) -> list[str]:
    """An unstable design model: the laws are derived for a stable plant (eq. 4)."""
    if model.is_stable:
        return []
    poles = ", ".join(f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z:.4g}"
                      for z in map(complex, model.poles))
    radius = max(abs(complex(z)) for z in model.poles)
    return [f"[model]: a1={model.a1!r}, a2={model.a2!r} is unstable, poles {poles} "
            f"(|z| up to {radius:.4g}); the controllers need both inside the unit circle: "
            f"identify the rig again (pamsim identify --data LOG.csv)"]


def parse_config(data: dict[str, Any], source: str = "") -> RigConfig:
    """Build a :class:`RigConfig` from parsed TOML; ConfigError listing every problem."""
    problems: list[str] = []
    known = set(_SECTIONS) | {"model"}
    for key in data:
        if key not in known:
            problems.append(f"[{key}]: unknown section (known: {', '.join(sorted(known))})")
    sections = {name: _section(name, cls, data.get(name), problems)
                for name, cls in _SECTIONS.items()}
    model = PAPER_MODEL
    raw_model = data.get("model")
    ts = sections["loop"].ts_s
    if raw_model is not None:
        if not isinstance(raw_model, dict):
            problems.append("[model]: expected a table")
        else:
            extra = set(raw_model) - set(_MODEL_KEYS)
            missing = set(_MODEL_KEYS) - set(raw_model)
            if extra:
                problems.append(f"[model]: unknown keys {sorted(extra)} (known: "
                                f"{', '.join(_MODEL_KEYS)}; ts comes from [loop].ts_s)")
            if missing:
                problems.append(f"[model]: missing keys {sorted(missing)}")
            if not extra and not missing:
                try:
                    model = SOPDTModel(**{k: raw_model[k] for k in _MODEL_KEYS}, ts=ts)
                except ValueError as exc:
                    problems.append(f"[model]: {exc}")
                else:
                    problems += _model_problems(model)
    elif not math.isclose(ts, PAPER_MODEL.ts, rel_tol=1e-9) and ts > 0:
        problems.append(f"[loop].ts_s={ts!r} s differs from the paper model's "
                        f"{PAPER_MODEL.ts} s: give a [model] identified at that rate")
    cfg = RigConfig(**sections, model=model, source=source)
    if not problems:
        problems = validate(cfg)
    if problems:
        where = f" in {source}" if source else ""
        raise ConfigError(f"invalid rig configuration{where}:\n  " + "\n  ".join(problems))
    return cfg


def load_config(path) -> RigConfig:
    """Read and validate a rig TOML file (examples/rig.toml documents every key)."""
    data = read_toml(path, "rig configuration")
    return parse_config(data, source=str(path))


def dump_config(cfg: RigConfig, path) -> None:
    """Write a whole configuration with tomli_w (comments are not kept)."""
    data = cfg.as_dict()
    data["model"] = {k: data["model"][k] for k in _MODEL_KEYS}
    Path(path).write_text(tomli_w.dumps(data))


def _toml_value(value: Any) -> str:
    return tomli_w.dumps({"x": value}).split("=", 1)[1].strip()


def _set_keys_in_section(text: str, section: str, values: dict[str, Any]) -> str:
    """Set ``key = value`` lines inside ``[section]``, keeping everything else verbatim."""
    lines = text.splitlines(keepends=True)
    header = re.compile(r"^\s*\[\s*" + re.escape(section) + r"\s*\]\s*(#.*)?$")
    any_header = re.compile(r"^\s*\[")
    start = next((i for i, line in enumerate(lines) if header.match(line)), None)
    if start is None:
        if lines and not lines[-1].endswith("\n"):
            lines[-1] += "\n"
        block = [f"\n[{section}]\n"] + [f"{k} = {_toml_value(v)}\n" for k, v in values.items()]
        return "".join(lines + block)
    end = next((i for i in range(start + 1, len(lines)) if any_header.match(lines[i])),
               len(lines))
    pending = dict(values)
    for i in range(start + 1, end):
        for key in list(pending):
            m = re.match(r"^(\s*" + re.escape(key) + r"\s*=\s*)([^#\n]*?)(\s*#.*)?(\r?\n)?$",
                         lines[i])
            if m:
                lines[i] = (m.group(1) + _toml_value(pending.pop(key)) + (m.group(3) or "")
                            + (m.group(4) or ""))
    insert = [f"{k} = {_toml_value(v)}\n" for k, v in pending.items()]
    lines[start + 1:start + 1] = insert
    return "".join(lines)


def write_calibration(path, scale_deg_per_v: float, offset_deg: float,
                      when: datetime | None = None) -> RigConfig:
    """Store a potentiometer calibration in the ``[calibration]`` section of ``path``.

    The section is edited in place, so comments and the rest of the file are kept;
    the result is re-read and checked, and the file is only replaced if it parses to
    the new values. Returns the new configuration.
    """
    path = Path(path)
    when = when or datetime.now(UTC)
    values = {"scale_deg_per_v": float(scale_deg_per_v), "offset_deg": float(offset_deg),
              "calibrated": True, "calibrated_utc": when.strftime("%Y-%m-%dT%H:%M:%SZ")}
    raw = path.read_bytes()
    bom = raw.startswith(b"\xef\xbb\xbf")  # kept as the file had it
    text = raw.decode("utf-8-sig")
    new_text = _set_keys_in_section(text, "calibration", values)
    try:
        cfg = parse_config(tomllib.loads(new_text), source=str(path))
    except tomllib.TOMLDecodeError as exc:  # pragma: no cover - the edit is line based
        raise ConfigError(f"could not update [calibration] in {str(path)!r}: {exc}") from None
    cal = cfg.calibration
    if not (math.isclose(cal.scale_deg_per_v, values["scale_deg_per_v"])
            and math.isclose(cal.offset_deg, values["offset_deg"]) and cal.calibrated):
        raise ConfigError(f"could not update [calibration] in {str(path)!r} in place; "
                          f"set scale_deg_per_v={values['scale_deg_per_v']!r} and "
                          f"offset_deg={values['offset_deg']!r} by hand")
    with replacing(path) as tmp:
        tmp.write_bytes((b"\xef\xbb\xbf" if bom else b"") + new_text.encode())
    return cfg
