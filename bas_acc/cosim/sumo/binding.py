"""The libsumo binding of :class:`~bas_acc.cosim.sumo.SumoWorld`: the only importer of libsumo.

:func:`_libsumo` imports it lazily (so ``import bas_acc.cosim.sumo`` stays light) and
:class:`SumoBinding`, the base class of ``SumoWorld``, holds the libsumo session and the
per-vehicle reads and writes: start (with ``--error-log``) and close, the one-simulation-
per-process guard (``_open``), SUMO's messages polled from the error log, each step's
measurement of the controlled vehicles and their leaders, collisions, speed commands,
the scripted lead's speed, the traffic and the mirrored vehicles of other simulators.

It maps "no leader" to ``None``, adds a vehicle's minGap back to SUMO's leader gap
(``vehicle.getLeader`` excludes it) and reports collisions from
``simulation.getCollisions``. libsumo holds one simulation per process: a second world
started while one is open raises :class:`WorldFatalError`; after ``close()`` another may
start. The attributes it reads (``config_path``, ``dt``, ``vehicles``, ``_snap``, ...)
are set by ``SumoWorld``.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import ClassVar

from bas_acc.cosim.sumo.checks import _one_line, parse_messages
from bas_acc.cosim.world import LeadSnapshot, TrafficSnapshot, WorldEvent, WorldSnapshot
from bas_acc.errors import WorldError, WorldFatalError
from bas_acc.vehicle import FollowerState

__all__ = ["SumoBinding"]

_INF = math.inf


def _libsumo() -> ModuleType:
    """Import libsumo; its import-time notices (e.g. a pyarrow version note) go to stderr."""
    mod = sys.modules.get("libsumo")
    if mod is not None:
        return mod
    with contextlib.redirect_stdout(sys.stderr):
        import libsumo
    return libsumo


class SumoBinding:
    """The libsumo session and the per-vehicle reads and writes of a SUMO world."""

    _open: ClassVar[SumoBinding | None] = None  # the world holding libsumo's simulation

    @property
    def is_open(self) -> bool:
        """Whether this world holds the process's libsumo simulation."""
        return SumoBinding._open is self

    def _start(self, seed: int | None) -> None:
        other = SumoBinding._open
        if other is not None and other is not self:
            raise WorldFatalError(
                f"libsumo runs one simulation per process and {other.config_path.name} is open; "
                "close() that world first"
            )
        ls = _libsumo()
        if other is None and ls.isLoaded():
            raise WorldFatalError(
                "libsumo already has a simulation loaded in this process (not by a SumoWorld)"
            )
        self._logdir = Path(tempfile.mkdtemp(prefix="bas_acc_sumo_"))
        log_path = self._logdir / "sumo-messages.log"
        log_path.touch()
        try:
            ls.start([*self.sumo_args(seed), "--error-log", str(log_path)])
        except BaseException as exc:  # libsumo raises TraCIException / FatalTraCIError
            with contextlib.suppress(Exception):
                ls.close()
            text = log_path.read_text(errors="replace")
            shutil.rmtree(self._logdir, ignore_errors=True)
            self._logdir = None
            if not isinstance(exc, Exception):  # Ctrl-C: cleaned up, on its way
                raise
            first_error = text[text.find("Error: ") :] if "Error: " in text else ""
            why = " ".join(first_error.split("Error: ", 2)[1].split()) if first_error else ""
            if not why:
                why = _one_line(exc)
                if why == "Process Error":
                    why += " (SUMO wrote the reason to stderr)"
            raise WorldError(f"SUMO failed to start {self.config_path.name}: {why}") from None
        SumoBinding._open = self
        self._ls = ls
        self._log = log_path.open(encoding="utf-8", errors="replace")

    def close(self) -> None:
        """End the simulation and release libsumo; safe to call twice."""
        if SumoBinding._open is self:
            SumoBinding._open = None
            try:
                self._ls.close()
            except Exception:  # noqa: BLE001 - closing a broken simulation must not raise
                pass
            self._poll_messages()
        if self._log is not None:
            self._log.close()
            self._log = None
        if self._logdir is not None:
            shutil.rmtree(self._logdir, ignore_errors=True)
            self._logdir = None

    def _poll_messages(self) -> list[WorldEvent]:
        """SUMO's warnings and errors written since the last poll, as one-line events.

        SUMO buffers its ``--error-log``; messages may arrive late, so each event
        carries the ``time=`` SUMO wrote into it when there is one.
        """
        if self._log is None:
            return []
        text = self._log.read()
        if not text:
            return []
        now = self._snap.t if self._snap is not None else self.begin
        out = parse_messages(text, now)
        self.warning_count += sum(ev.kind == "warning" for ev in out)
        self.messages.extend(out)
        return out

    def _bind_libsumo(self) -> None:
        """Bind the libsumo functions the step calls, once (single and many egos)."""
        v, sim = self._ls.vehicle, self._ls.simulation
        self._get_leader = v.getLeader
        self._get_speed = v.getSpeed
        self._get_accel = v.getAcceleration
        self._get_distance = v.getDistance
        self._set_speed = v.setSpeed
        self._sim_step = sim.step
        self._sim_time = sim.getTime
        self._colliding = sim.getCollidingVehiclesNumber
        self._arrived_number = sim.getArrivedNumber
        self._arrived_ids = sim.getArrivedIDList

    def apply(self, follower: FollowerState | None) -> None:
        """Command ego to ``follower.v`` [m/s] for the next step; ``None`` lets SUMO drive it.

        Only the speed is applied; SUMO advances ego's position by ``v·dt``.
        """
        if follower is None:
            if self._commanded:
                self._set_speed(self.ego_id, -1.0)  # hand control back to SUMO's model
                self._commanded = False
            return
        speed = follower.v
        if self._external and 0.0 <= speed < _INF:
            try:
                self._set_speed(self.ego_id, speed)
            except Exception as exc:  # noqa: BLE001 - ego left between step() and apply()
                raise WorldError(f"cannot command ego {self.ego_id!r}: {_one_line(exc)}") from None
            self._commanded = True
            return
        if SumoBinding._open is not self:
            raise WorldError("SumoWorld is not running: call reset() first")
        if not self._external:
            raise WorldError("ego_model='sumo' drives ego itself: call apply(None)")
        if not math.isfinite(speed):
            raise WorldError(f"commanded ego speed must be finite, got v={speed!r}")
        self._set_speed(self.ego_id, 0.0)  # a negative speed: stop (SUMO reads v < 0 as "resume")
        self._commanded = True

    def traffic(self) -> TrafficSnapshot:
        """Every vehicle in SUMO's network now (ego and mirrored ones included): ids, speeds."""
        if SumoBinding._open is not self:
            raise WorldError("SumoWorld is not running: call reset() first")
        ids = self._ls.vehicle.getIDList()
        get_speed = self._get_speed
        return TrafficSnapshot(ids, tuple(map(get_speed, ids)))

    def _look_for_lead(self) -> None:
        vehicle = self._ls.vehicle
        if self.lead_id in vehicle.getIDList():
            self._lead_in_net = True
            self._lead_pending = False
            if self._profile:
                vehicle.setSpeedMode(self.lead_id, 0)

    def _command_lead(self, t_next: float) -> None:
        """Set the scripted lead's speed for the step ending at ``t_next`` (when it changes)."""
        if not (self._scripting and self._lead_in_net):
            return
        v = self.scenario.lead_speed_at(t_next - self.begin)  # type: ignore[union-attr]
        if v != self._lead_v_set:
            self._ls.vehicle.setSpeed(self.lead_id, v)  # holds until set again
            self._lead_v_set = v
        if len(self._profile) == 1:
            self._scripting = False

    def _measure(self, ended: str | None) -> WorldSnapshot:
        """Read ego and its leader from SUMO.

        Accelerations are SUMO's own definition, ``(v − v_prev)/dt`` (what
        ``vehicle.getAcceleration`` returns), computed from the speeds of the last
        step when the vehicle is the same, to spare two libsumo calls per step.
        """
        ego = self.ego_id
        t = self._sim_time()
        get_speed = self._get_speed
        prev = self._snap
        try:
            v = get_speed(ego)
            x = self._x0 + self._get_distance(ego)
            leader = self._get_leader(ego, self.leader_range)
            if leader is not None and not leader[0]:  # None or ("", -1.0), by a legacy flag
                leader = None
        except Exception:  # noqa: BLE001 - ego is gone (arrived, removed, teleported)
            if prev is None:
                raise WorldError(f"ego {ego!r} left the simulation at t={t:.2f} s") from None
            return WorldSnapshot(
                t, prev.ego_x, prev.ego_v, prev.ego_a, None, None, ended or "ego_left"
            )
        if prev is None:
            a = self._get_accel(ego)
        else:
            a = (v - prev.ego_v) / self.dt
        if leader is None:
            return WorldSnapshot(t, x, v, a, None, None, ended)
        lid, gap = leader
        D = gap + self.ego_min_gap
        lv = get_speed(lid)
        old = prev.lead if prev is not None else None
        la = (lv - old.v) / self.dt if old is not None and old.id == lid else self._get_accel(lid)
        return WorldSnapshot(t, x, v, a, LeadSnapshot(lid, x + D, lv, la), D, ended)

    def _collisions(self, events: list[WorldEvent]) -> str | None:
        ended = None
        t = self._sim_time()
        for c in self._ls.simulation.getCollisions():
            key = (c.collider, c.victim)
            if key in self._seen_collisions:
                continue
            self._seen_collisions.add(key)
            events.append(
                WorldEvent(
                    t,
                    "collision",
                    {
                        "collider": c.collider,
                        "victim": c.victim,
                        "type": c.type,
                        "lane": c.lane,
                        "pos": c.pos,
                        "collider_speed": c.colliderSpeed,
                        "victim_speed": c.victimSpeed,
                    },
                )
            )
            if self.collision_ends and self.ego_id in key:
                ended = "collision"
        return ended

    def apply_vehicles(self, states: list[FollowerState | None]) -> None:
        """Command each external vehicle's speed for the next step; ``None``: SUMO drives it."""
        set_speed = self._set_speed
        snaps = self._snaps
        for i, state in enumerate(states):
            if snaps[i].ended is not None:
                continue
            vid = self.vehicles[i]
            if state is None:
                if self._commanded_many[i]:
                    set_speed(vid, -1.0)
                    self._commanded_many[i] = False
                continue
            if not self._external[i]:
                raise WorldError(f"SUMO's own model drives {vid!r}: apply None for it")
            speed = state.v
            if not math.isfinite(speed):
                raise WorldError(f"commanded speed of {vid!r} must be finite, got v={speed!r}")
            try:
                set_speed(vid, speed if speed >= 0.0 else 0.0)
            except Exception as exc:  # noqa: BLE001 - it left between step() and apply()
                raise WorldError(f"cannot command {vid!r}: {_one_line(exc)}") from None
            self._commanded_many[i] = True

    def _measure_many(
        self, t: float, prev: Sequence[WorldSnapshot], gone: Mapping[str, str]
    ) -> tuple[WorldSnapshot, ...]:
        """Each controlled vehicle and its leader, as :meth:`_measure` reads ego's."""
        get_speed, get_leader, get_distance = self._get_speed, self._get_leader, self._get_distance
        dt, rng = self.dt, self.leader_range
        new = tuple.__new__  # the named tuples without their Python-level __new__
        speeds: dict[str, float] = {}  # this pass's speeds, by id (a leader read once)
        out = []
        for i, vid in enumerate(self.vehicles):
            p = prev[i] if prev else None
            if p is not None and p.ended is not None:  # gone: stays gone
                out.append(p)
                continue
            why = gone.get(vid)
            if why is not None and p is not None:
                out.append(WorldSnapshot(t, p.ego_x, p.ego_v, p.ego_a, None, None, why))
                continue
            try:
                v = get_speed(vid)
                x = self._x0s[i] + get_distance(vid)
                leader = get_leader(vid, rng)
            except Exception:  # noqa: BLE001 - removed, teleported
                if p is None:
                    raise WorldError(f"{vid!r} left the simulation at t={t:.2f} s") from None
                out.append(WorldSnapshot(t, p.ego_x, p.ego_v, p.ego_a, None, None, "ego_left"))
                continue
            speeds[vid] = v
            a = (v - p.ego_v) / dt if p is not None else self._get_accel(vid)
            if leader is None or not leader[0]:
                out.append(new(WorldSnapshot, (t, x, v, a, None, None, None)))
                continue
            lid, gap = leader
            D = gap + self._min_gaps[i]
            lv = speeds.get(lid)  # a controlled leader was read in this pass
            if lv is None:
                lv = get_speed(lid)
            old = p.lead if p is not None else None
            la = (lv - old.v) / dt if old is not None and old.id == lid else self._get_accel(lid)
            lead = new(LeadSnapshot, (lid, x + D, lv, la))
            out.append(new(WorldSnapshot, (t, x, v, a, lead, D, None)))
        return tuple(out)

    def _collisions_many(self, events: list[WorldEvent], collided: set[str]) -> str | None:
        """SUMO's collisions, each with ``vehicle`` (the controlled one in it, collider first)."""
        ended = None
        t = self._sim_time()
        for c in self._ls.simulation.getCollisions():
            key = (c.collider, c.victim)
            if key in self._seen_collisions:
                continue
            self._seen_collisions.add(key)
            detail = {
                "collider": c.collider, "victim": c.victim, "type": c.type, "lane": c.lane,
                "pos": c.pos, "collider_speed": c.colliderSpeed, "victim_speed": c.victimSpeed,
            }  # fmt: skip
            mine = next((vid for vid in key if vid in self._index), None)
            if mine is not None:
                detail["vehicle"] = mine
                collided.add(mine)
                if self.collision_ends:
                    ended = "collision"
            events.append(WorldEvent(t, "collision", detail))
        return ended

    # ------------------------------------------------------------- mirrored vehicles
    def mirror_vehicle(
        self, vid: str, lane: int, x_front: float, v: float, length: float, *,
        edge: str = "road", route: str = "r_road", vtype: str = "hw_vehicle",
    ) -> None:  # fmt: skip
        """Place ``vid`` so that after the next :meth:`step` it is where another simulator has it.

        It is then on lane ``lane`` of ``edge`` with its front bumper at ``x_front`` [m]
        and speed ``v`` [m/s]. It is added first if needed (``moveTo`` inserts it at once,
        without SUMO's insertion checks), with speed checks and lane changes off. The
        position put now is one step back along SUMO's own update: ``v·dt`` (Euler) or
        ``(v_prev + v)/2·dt`` (ballistic).
        """
        veh = self._ls.vehicle
        v_prev = self._mirrored.get(vid)
        if v_prev is None:
            veh.add(vid, route, vtype, depart="now", departLane=str(lane),
                    departPos="0", departSpeed=repr(max(v, 0.0)))  # fmt: skip
            v_prev = max(v, 0.0)
        if self.step_method == "ballistic":
            pos = x_front - 0.5 * (v_prev + v) * self.dt
        else:
            pos = x_front - v * self.dt
        self._move_to(vid, f"{edge}_{lane}", pos)
        if vid not in self._mirrored:
            veh.setSpeedMode(vid, 0)
            veh.setLaneChangeMode(vid, 0)
            if abs(veh.getLength(vid) - length) > 1e-9:
                veh.setLength(vid, length)
        self._set_speed(vid, v)
        self._mirrored[vid] = v

    def remove_vehicle(self, vid: str) -> None:
        """Take a mirrored vehicle out of SUMO at once."""
        if self._mirrored.pop(vid, None) is not None:
            self._ls.vehicle.remove(vid)

    def remeasure(self) -> WorldSnapshot:
        """Re-read the current snapshot (after placing vehicles without stepping)."""
        self._snap = self._measure(None)
        return self._snap
