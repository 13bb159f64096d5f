"""Bring your own controller: the protocol a policy follows to drive the twin's chair.

A policy is any object with two methods::

    class MyPolicy:
        def reset(self, info: ScenarioInfo) -> None:
            '''A new run starts: what a real chair knows before it moves.'''
        def act(self, observation: Observation) -> tuple[float, float]:
            '''(u_ref m/s, ω_ref rad/s) for the next 0.1 s control period.'''

``act`` gets a :class:`twin.observation.Observation` every control period (``DT`` = 0.1 s):
the laser scan, the wheel encoders and the time — what the chair's own computer would
have, never the ground truth. ``reset`` gets a :class:`ScenarioInfo`: the chair's build
(control point, width, footprint, wheels, laser mount), the control period, the time
limit and the sensors' settings — nothing of the room, the doorway or the start pose.
The command is held for the period, as the chair's low-level servo applies it.

:func:`wheelchair_twin.pipeline.evaluation.run.run_scenario` (``policy=``),
``wheelchair-twin run --policy module:Class`` and ``wheelchair-twin validate --policy
module:Class`` (or ``policy = "module:Class"`` in a gains file's ``[gains.NAME]``) run a
policy against the twin and judge it with the same metrics and reports as the paper's
pipeline, which is one implementation of the protocol (:class:`DoorCrossingPolicy`).

A policy may also have, for the reports only (all optional):

* ``done`` (bool): it has finished; the run stops ``settle`` s later (default: never —
  the run lasts the scenario's time limit);
* ``result`` (str): its own verdict once done (``"crossed"``, ``"blocked"`` …; shown as
  the run's ``result``, default ``"timeout"``);
* ``phase`` (str): what it is doing now (samples, default ``"run"``).

Whether the chair crossed, collided, how comfortably — the metrics — come from the
twin's ground truth after the fact (:mod:`wheelchair_twin.pipeline.evaluation.metrics`),
whatever the policy says.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

from wheelchair_twin.pipeline.beliefs import BeliefReader
from wheelchair_twin.pipeline.loop import DT, DoorCrossing, LoopConfig, Snapshot
from wheelchair_twin.twin.errors import InputError
from wheelchair_twin.twin.logs import Beliefs
from wheelchair_twin.twin.observation import Observation


@dataclass(frozen=True)
class ScenarioInfo:
    """What a policy may know before a run: the chair and its sensors, not the room.

    Attributes:
        name: the scenario's name (for logs).
        chair: the chair's build, a :class:`twin.sim.ChairGeometry` (``control_point``,
            ``width``, ``footprint``, ``track``, ``wheel_radius``, ``laser_mount``).
        period: the control period (s): ``act`` is called this often.
        time_limit: the run stops after this (s).
        beams, fov_deg, max_range: the laser's settings.
        encoder_ticks: encoder ticks per wheel revolution.
    """

    name: str
    chair: object
    period: float
    time_limit: float
    beams: int
    fov_deg: float
    max_range: float
    encoder_ticks: int

    @classmethod
    def of(cls, scenario, chair) -> ScenarioInfo:
        """The info of ``scenario`` run with ``chair`` (a ``ChairGeometry``)."""
        n = scenario.noise
        return cls(scenario.name, chair, DT, float(scenario.time_limit), int(n.beams),
                   float(n.fov_deg), float(n.max_range), int(n.encoder_ticks))


@runtime_checkable
class Policy(Protocol):
    """The protocol (module doc): ``reset(info)`` then ``act(observation)`` each period."""

    def reset(self, info: ScenarioInfo) -> None: ...

    def act(self, observation: Observation) -> tuple[float, float]: ...


class DoorCrossingPolicy:
    """The paper's pipeline (:class:`pipeline.loop.DoorCrossing`) as a :class:`Policy`.

    Besides the protocol it hands the run loop what the pipeline believes, for the
    metrics (:meth:`snapshot`), the views (:attr:`pipeline`) and the bags (:meth:`beliefs`).
    """

    def __init__(self, config: LoopConfig | None = None) -> None:
        self.config = config
        self.pipeline: DoorCrossing | None = None
        self._reader = BeliefReader()

    def reset(self, info: ScenarioInfo) -> None:
        self.pipeline = DoorCrossing(info.chair, self.config)
        self._reader = BeliefReader()

    def act(self, observation: Observation) -> tuple[float, float]:
        return self.pipeline.step(observation)

    @property
    def done(self) -> bool:
        return self.pipeline.phase == "done"

    @property
    def result(self) -> str:
        return self.pipeline.result

    @property
    def phase(self) -> str:
        return self.pipeline.phase

    @property
    def started(self) -> bool:
        """Whether the pipeline's global frame (the SLAM frame) exists yet."""
        return self.pipeline.detected_at is not None

    @property
    def theta_hat(self):
        return self.pipeline.controller.theta_hat

    def snapshot(self, t: float) -> Snapshot:
        return self.pipeline.snapshot(t)

    def beliefs(self, full: bool = True) -> Beliefs | None:
        """What the pipeline believes (None before its global frame exists); ``full``:
        with the map (else the pose and the plan only)."""
        return self._reader.read(self.pipeline, full)


def load_policy(spec: str, option: str = "--policy", source: str = "<argument>") -> Policy:
    """A new policy from ``"module:Class"`` or ``"path/to/file.py:Class"``.

    The class is called without arguments. A module is looked up on ``sys.path`` and then
    in the working directory (appended, so that it never shadows an installed package);
    a file path is loaded as it is. Anything wrong — no ``:``, no such module or class, a
    class without ``act()`` or ``reset()``, a constructor that raises — is an
    :class:`InputError` naming ``option``.
    """
    cls = policy_class(spec, option, source)
    try:
        policy = cls()
    except Exception as exc:  # noqa: BLE001 - the user's constructor, any failure
        raise InputError(source, option, f"{spec}: {cls.__name__}() failed: "
                         f"{type(exc).__name__}: {exc}") from None
    return policy


def absolute_spec(spec: str) -> str:
    """``spec`` with a file path made absolute (so that it means the same file in a pool
    worker or after a ``cd``); a module spec unchanged."""
    name, sep, attr = str(spec).rpartition(":")
    if sep and (name.endswith(".py") or os.sep in name):
        return f"{Path(name).resolve()}:{attr}"
    return str(spec)


def policy_class(spec: str, option: str = "--policy", source: str = "<argument>") -> type:
    """The class named by ``spec`` (:func:`load_policy`), checked for the protocol; errors
    name ``source`` (the file that gave the spec) and ``option``."""
    module_name, sep, attr = str(spec).rpartition(":")
    if not sep or not module_name or not attr:
        raise InputError(source, option, f"expected module:Class or file.py:Class, "
                         f"got {spec!r}")
    module = _module(module_name, spec, option, source)
    obj = module
    for part in attr.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise InputError(source, option, f"{spec}: module {module_name!r} has no "
                             f"{attr!r}")
    if not isinstance(obj, type):
        raise InputError(source, option, f"{spec}: {attr!r} is not a class")
    missing = [m for m in ("reset", "act") if not callable(getattr(obj, m, None))]
    if missing:
        raise InputError(source, option, f"{spec}: {attr} has no "
                         f"{' or '.join(m + '()' for m in missing)}; a policy needs "
                         "reset(info) and act(observation)")
    return obj


def _module(name: str, spec: str, option: str, source: str):
    if name.endswith(".py") or os.sep in name:
        path = Path(name)
        if not path.is_file():
            raise InputError(source, option, f"{spec}: no such file {name!r}")
        digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:16]
        key = f"_wheelchair_twin_policy_{digest}"
        if key in sys.modules:
            return sys.modules[key]
        loader = importlib.util.spec_from_file_location(key, path)
        module = importlib.util.module_from_spec(loader)
        sys.modules[key] = module
        try:
            loader.loader.exec_module(module)
        except Exception as exc:  # noqa: BLE001 - the user's module, any failure
            del sys.modules[key]
            raise InputError(source, option, f"{spec}: importing {name} failed: "
                             f"{type(exc).__name__}: {exc}") from None
        return module
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and (name == exc.name or name.startswith(exc.name + ".")):
            raise InputError(source, option, f"{spec}: no module named {exc.name!r} "
                             "(on sys.path or in the working directory)") from None
        raise InputError(source, option, f"{spec}: importing {name} failed: "
                         f"{type(exc).__name__}: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - the user's module, any failure
        raise InputError(source, option, f"{spec}: importing {name} failed: "
                         f"{type(exc).__name__}: {exc}") from None
