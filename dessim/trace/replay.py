"""The one replay of a mission's event log: carrier and UAV states over simulation time.

A trace sees the event stream only (:mod:`dessim.events`). :class:`Replay`
rebuilds the motion between events from it: the carrier's pose from the ``leg``
event, which carries the whole :class:`dessim.kinematics.LegProfile`
(``position``, ``speed``, ``heading_at``), and a flying UAV's position from its
``launch`` event (position, target, speed) through
:func:`dessim.kinematics.flight_position`. No motion formula is repeated here.

It also decides *when* the state is sampled: at times k · period (period
``round(1e9 / rate)`` ns, k = 1, 2, …) strictly between events, but only while
something moves (the carrier turning or driving, or a UAV flying), plus once
at each distinct event time, after all the events of that instant. Times are
seconds from the mission start and integer nanoseconds (``round(t · 1e9)``)
for sample times; positions metres in ``world`` (x, y on the ground, z up);
headings radians; energy the fraction of a full battery.

The trace writer (:mod:`dessim.trace.writer`) turns each :class:`Sample` into
messages while the simulation runs; the renderer (:mod:`dessim.trace.render`)
replays the ``/events`` read back from a file through the same class, so the
picture shows exactly the positions the trace holds. Pure Python: no protobuf,
no MCAP.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from dessim.errors import InputError
from dessim.events import Event
from dessim.kinematics import LegProfile, PolylineLeg, flight_back_position, flight_position
from dessim.scenario import Point3 as Point3D
from dessim.scenario import Scenario
from dessim.trace.schema import (
    AIRBORNE_STATES,
    ENERGY_DIGITS,
    FINAL_STATES,
    MOVING_STATES,
    UAV_STATES,
    clean_energy,
    to_nanoseconds,
)

#: The carrier's phases while it turns or drives (the phase-start event kinds).
MOVING_PHASES = frozenset({"turn", "accelerate", "cruise", "decelerate"})


#: Sampling rates a trace accepts (Hz of simulation time): at least one sample in
#: 1000 s, at most one per microsecond.
MIN_RATE_HZ = 1e-3
MAX_RATE_HZ = 1e6


def sampling_period_ns(rate: float) -> int:
    """The sampling period in ns of a sampling ``rate`` in Hz of simulation time."""
    if not (math.isfinite(rate) and MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
        raise InputError(
            "rate", f"must be a number of Hz from {MIN_RATE_HZ:g} to {MAX_RATE_HZ:g}, not {rate}"
        )
    return max(1, round(1e9 / rate))


def leg_from_event(data: Mapping[str, Any]) -> LegProfile:
    """The :class:`LegProfile` carried whole by a ``leg`` event."""
    values = {f.name: data[f.name] for f in fields(LegProfile)}
    values["start"] = (float(data["start"][0]), float(data["start"][1]))
    values["end"] = (float(data["end"][0]), float(data["end"][1]))
    if data.get("segments"):  # a polyline leg around obstacles (dessim.kinematics)
        segments = tuple(leg_from_event(segment) for segment in data["segments"])
        return PolylineLeg(**values, segments=segments)
    return LegProfile(**values)


def uav_index(entity: str) -> int:
    """The UAV number of an entity ``uav/N``."""
    return int(entity.rsplit("/", 1)[1])


def _xyz(values: Sequence[Any]) -> Point3D:
    return (float(values[0]), float(values[1]), float(values[2]))


def flown_position(
    start: Point3D, target: Point3D, speed: float, launch: float, t: float
) -> Point3D:
    """Where a UAV launched at ``launch`` s from ``start`` towards ``target`` is at ``t`` s.

    Straight flight at constant ``speed`` (m/s): the kinematics' ``flight_position``.
    """
    travelled = speed * (t - launch)
    return flight_position(start[:2], target, travelled)


def flown_back_position(
    task: Point3D, stop: Point3D, speed: float, start: float, t: float
) -> Point3D:
    """Where a collect UAV that left ``task`` at ``start`` s for ``stop`` is at ``t`` s.

    Straight flight down to the stop's ground point at ``speed`` (m/s): the kinematics'
    ``flight_back_position``.
    """
    return flight_back_position(task, stop[:2], speed * (t - start))


@dataclass(slots=True)
class UAVTrack:
    """What the replay knows of one UAV so far (mutable; owned by the :class:`Replay`).

    ``position`` is the last one computed: at the last sample while the UAV flies,
    the carrier's deck while it is carried or unloaded, the end of its flight after.
    ``heading`` is its frame's +x: the carrier's heading from the unload on, then its
    flight's ground track (0 for a vertical climb). A straight flight goes from
    ``start`` at ``move_time`` towards ``target`` at ``speed``: the outbound flight
    from the launch, and in a collect mission the return leg from the task (served
    at ``served``, left at ``return_time``) to the recovery stop (``returned``).
    ``energy`` is the fraction of a full battery left, like ``position`` the last one
    computed: in the air (flying out, and in a collect mission also serving, flying
    back, waiting and landing) it falls from 1 at the launch at the launch event's
    ``drain_rate`` (per second: :func:`dessim.kinematics.battery_drain_rate`), clamped
    to [0, 1] and rounded (:func:`dessim.trace.schema.clean_energy`); at the end it is
    the event's.
    """

    uav: int
    task: int
    state: str = "carried"
    stop: int = -1
    launch_time: float = 0.0
    move_time: float = 0.0
    start: Point3D = (0.0, 0.0, 0.0)
    target: Point3D = (0.0, 0.0, 0.0)
    speed: float = 0.0
    position: Point3D = (0.0, 0.0, 0.0)
    heading: float = 0.0
    energy: float = 1.0
    drain_rate: float = 0.0
    end_time: float | None = None
    served: Point3D | None = None
    returned: Point3D | None = None
    return_time: float | None = None
    return_speed: float = 0.0

    @property
    def launched(self) -> bool:
        return self.state not in ("carried", "unloading")


@dataclass(frozen=True)
class Flight:
    """One UAV's flight as the events tell it (times in s, positions in m)."""

    uav: int
    task: int
    stop: int
    launch: float
    speed: float
    start: Point3D
    target: Point3D
    end_time: float | None
    end: Point3D | None
    arrived: bool
    #: Collect missions: when the UAV left its task for the recovery stop (s), from
    #: where, towards where; None for a deploy flight or before it turns back.
    return_start: float | None = None
    served: Point3D | None = None
    home: Point3D | None = None

    def position_at(self, t: float) -> Point3D:
        """Where the UAV is at ``t`` s while in flight (the replay's straight flights).

        A collect flight: outbound to the task, there while it serves, then the return
        leg from ``return_start`` on.
        """
        start, served, home = self.return_start, self.served, self.home
        if start is not None and served is not None and home is not None and t >= start:
            return flown_back_position(served, home, self.speed, start, t)
        return flown_position(self.start, self.target, self.speed, self.launch, t)


@dataclass(frozen=True, slots=True)
class Sample:
    """The state at one sample time, handed out by :meth:`Replay.advance` and ``finish``.

    ``carrier`` is (x, y, heading, speed); ``live`` the UAVs with a frame to place:
    those whose flight ended at this sample, then every UAV being unloaded or flying;
    ``flying`` those moving in flight (positions just computed), ``airborne`` every UAV
    in the air, whose battery drains (energies just computed). At an event sample
    (``at_event``), ``changed`` lists the UAVs whose state changed since the last
    event sample and ``finished`` those whose flight ended, in order. The tracks are
    the replay's own, updated at the next sample: read them before asking for it.
    """

    ns: int
    at_event: bool
    carrier: tuple[float, float, float, float]
    phase: str
    leg: int
    carrier_moving: bool
    live: tuple[UAVTrack, ...]
    flying: tuple[UAVTrack, ...]
    changed: tuple[int, ...] = ()
    finished: tuple[int, ...] = ()
    airborne: tuple[UAVTrack, ...] = ()

    @property
    def time(self) -> float:
        """The sample time in seconds."""
        return self.ns / 1e9

    @property
    def carrier_status(self) -> bool:
        """Whether the carrier's status is reported here: at events and while it moves."""
        return self.at_event or self.carrier_moving


class Replay:
    """Carrier and UAV states rebuilt from a mission's events, sampled every ``period_ns``.

    Feed the events in time order: :meth:`advance` to the event's time (yielding the
    samples due before it), then :meth:`apply`; :meth:`finish` yields the last sample.
    :meth:`run` does all three for a whole event log.
    """

    def __init__(self, scenario: Scenario, task_order: Sequence[int], period_ns: int) -> None:
        if period_ns < 1:
            raise ValueError(f"the sampling period must be at least 1 ns, not {period_ns}")
        self.period_ns = period_ns
        self.leg: LegProfile | None = None
        self.leg_index = -1
        self.leg_start = 0.0
        #: Seconds the carrier stood broken down on the current leg, and since when now.
        self.leg_paused = 0.0
        self.broken_since: float | None = None
        self.phase = self.phase_before = "idle"
        self.collect = scenario.mission == "collect"
        self.carrier_pose = (scenario.carrier.start[0], scenario.carrier.start[1])
        self.carrier_heading = scenario.carrier.heading
        aboard = (scenario.carrier.start[0], scenario.carrier.start[1], 0.0)
        self.uavs = [UAVTrack(uav, task, position=aboard) for uav, task in enumerate(task_order)]
        self.active: dict[int, UAVTrack] = {}  # unloading or flying, in order of unload
        self.counts = dict.fromkeys(UAV_STATES, 0)
        self.counts["carried"] = len(self.uavs)
        self._changed: set[int] = set()  # UAVs whose state changed since the last event sample
        self._finished_now: list[int] = []
        self._next_sample_ns = period_ns
        self._pending_ns: int | None = None
        self._last_sample_ns = -1

    # --- state -----------------------------------------------------------------------------

    def carrier_state(self, t: float) -> tuple[float, float, float, float]:
        """Carrier x, y, heading and speed at time ``t`` (rebuilt from the current leg)."""
        leg = self.leg
        if leg is None or t >= self.leg_start + leg.duration + self.leg_paused:
            x, y = self.carrier_pose
            return x, y, self.carrier_heading, 0.0
        if self.broken_since is not None:  # broken down (dessim.simulation): it stands
            t = min(t, self.broken_since)
        local = t - self.leg_start - self.leg_paused
        drive = local - leg.turn_time
        x, y = leg.position(drive)
        return x, y, leg.heading_at(local), leg.speed(drive)

    @property
    def carrier_moving(self) -> bool:
        return self.phase in MOVING_PHASES

    @property
    def aboard(self) -> int:
        """UAVs on the carrier: those not unloaded yet and, in a collect mission, those stowed."""
        return self.counts["carried"] + self.counts["stowed"]

    def flights(self) -> tuple[Flight, ...]:
        """Every flight launched so far, by UAV number."""
        return tuple(
            Flight(
                uav=track.uav,
                task=track.task,
                stop=track.stop,
                launch=track.launch_time,
                speed=track.speed,
                start=track.start,
                target=track.target,
                end_time=track.end_time,
                end=track.position if track.end_time is not None else None,
                arrived=track.state in ("arrived", "stowed"),
                return_start=track.return_time,
                served=track.served,
                home=track.target if track.return_time is not None else None,
            )
            for track in self.uavs
            if track.launched
        )

    # --- sampling --------------------------------------------------------------------------

    def _sample(self, ns: int, at_event: bool) -> Sample:
        t = ns / 1e9
        self._last_sample_ns = ns
        carrier = self.carrier_state(t)
        live = [self.uavs[uav] for uav in self._finished_now]
        flying: list[UAVTrack] = []
        airborne: list[UAVTrack] = []
        for track in self.active.values():
            state = track.state
            if state in AIRBORNE_STATES:
                if state in MOVING_STATES:
                    fly = flown_back_position if state == "returning" else flown_position
                    track.position = fly(track.start, track.target, track.speed, track.move_time, t)
                    flying.append(track)
                # clean_energy, inline (the replay's most frequent line)
                energy = round(1.0 - track.drain_rate * (t - track.launch_time), ENERGY_DIGITS)
                track.energy = 1.0 if energy > 1.0 else (energy if energy > 0.0 else 0.0)
                airborne.append(track)
            live.append(track)
        changed: tuple[int, ...] = ()
        finished: tuple[int, ...] = ()
        if at_event:
            changed = tuple(sorted(self._changed))
            finished = tuple(self._finished_now)
            self._changed.clear()
            self._finished_now = []
        return Sample(
            ns,
            at_event,
            carrier,
            self.phase,
            self.leg_index,
            self.carrier_moving,
            tuple(live),
            tuple(flying),
            changed,
            finished,
            tuple(airborne),
        )

    def advance(self, ns: int) -> Iterator[Sample]:
        """The pending event sample and the periodic samples strictly before ``ns``."""
        if self._pending_ns is not None and ns > self._pending_ns:
            yield self._sample(self._pending_ns, at_event=True)
            self._pending_ns = None
        if self._next_sample_ns >= ns:
            return
        if not (self.carrier_moving or any(self.counts[s] for s in AIRBORNE_STATES)):
            # nothing moves between these two events: no samples needed
            steps = (ns - self._next_sample_ns + self.period_ns - 1) // self.period_ns
            self._next_sample_ns += steps * self.period_ns
            return
        while self._next_sample_ns < ns:
            if self._next_sample_ns > self._last_sample_ns:
                yield self._sample(self._next_sample_ns, at_event=False)
            self._next_sample_ns += self.period_ns

    def finish(self) -> Iterator[Sample]:
        """The last event sample, if one is pending."""
        if self._pending_ns is not None:
            ns, self._pending_ns = self._pending_ns, None
            yield self._sample(ns, at_event=True)

    def run(self, events: Iterable[Event]) -> Iterator[Sample]:
        """Every sample of a whole event log (in time order), the last one included."""
        for event in events:
            ns = to_nanoseconds(event.time)
            yield from self.advance(ns)
            self.apply(event, ns)
        yield from self.finish()

    # --- events ----------------------------------------------------------------------------

    def _end(self, track: UAVTrack, time: float, state: str) -> None:
        """The UAV's flight is over at ``time`` s, in final ``state``."""
        assert state in FINAL_STATES
        track.end_time = time
        self._set_state(track, state)
        self.active.pop(track.uav, None)
        self._finished_now.append(track.uav)

    def _set_state(self, track: UAVTrack, state: str) -> None:
        self.counts[track.state] -= 1
        self.counts[state] += 1
        track.state = state
        self._changed.add(track.uav)

    def apply(self, event: Event, ns: int) -> None:
        """Apply one event at ``ns`` = ``to_nanoseconds(event.time)``; its sample is pending."""
        d = event.data
        kind = event.kind
        if kind == "leg":
            self.leg = leg_from_event(d)
            self.leg_index = int(d["leg"])
            self.leg_start = event.time
            self.leg_paused = 0.0
            self.carrier_pose = self.leg.end
            self.carrier_heading = self.leg.heading
        elif kind in MOVING_PHASES:
            self.phase = kind
        elif kind == "arrive" and self.collect:
            # a collect carrier at a stop waits for its landings unless it unloads first
            self.phase = "recovering"
        elif kind == "arrive" or kind == "depart" or kind == "home":
            self.phase = "stopped"
        elif kind == "unload":
            self.phase = "unloading"
            x, y, heading, _ = self.carrier_state(event.time)
            for uav in d["uavs"]:
                while uav >= len(self.uavs):  # a spare UAV (dessim.simulation)
                    self.uavs.append(UAVTrack(len(self.uavs), -1, position=(x, y, 0.0)))
                    self.counts["carried"] += 1
                track = self.uavs[uav]
                track.position = (x, y, 0.0)
                track.heading = heading
                self.active[uav] = track
                self._set_state(track, "unloading")
        elif kind == "launch":
            track = self.uavs[uav_index(event.entity)]
            track.task = int(d["task"])
            track.start = _xyz(d["position"])
            track.target = _xyz(d["target"])
            track.stop = int(d["stop"])
            track.launch_time = event.time
            track.speed = float(d["speed"])
            track.move_time = event.time
            track.drain_rate = float(d.get("drain_rate", 0.0))
            track.energy = 1.0
            track.position = track.start
            dx, dy = track.target[0] - track.start[0], track.target[1] - track.start[1]
            track.heading = math.atan2(dy, dx) if (dx or dy) else 0.0
            self.active[track.uav] = track
            self._set_state(track, "flying")
            if self.collect and self.phase == "unloading":
                # launched: the carrier now waits for the landings it is due (until it departs)
                self.phase = "recovering"
        elif kind in ("arrival", "depleted", "lost"):
            track = self.uavs[uav_index(event.entity)]
            track.position = _xyz(d["position"])
            track.energy = clean_energy(float(d["energy_left"])) if kind == "arrival" else 0.0
            self._end(track, event.time, "arrived" if kind == "arrival" else kind)
        elif kind == "serving":  # collect: at the task, serving it
            track = self.uavs[uav_index(event.entity)]
            track.position = track.served = _xyz(d["position"])
            self._set_state(track, "serving")
        elif kind == "returning":  # collect: the return leg to the recovery stop
            track = self.uavs[uav_index(event.entity)]
            track.start = track.position = _xyz(d["position"])
            track.target = _xyz(d["target"])
            track.speed = float(d["speed"])
            track.move_time = track.return_time = event.time
            dx, dy = track.target[0] - track.start[0], track.target[1] - track.start[1]
            track.heading = math.atan2(dy, dx) if (dx or dy) else track.heading
            self._set_state(track, "returning")
        elif kind == "waiting":  # collect: hovering at the recovery stop, in the queue
            track = self.uavs[uav_index(event.entity)]
            track.position = track.returned = _xyz(d["position"])
            self._set_state(track, "waiting")
        elif kind == "landing":
            self._set_state(self.uavs[uav_index(event.entity)], "landing")
        elif kind == "stowed":  # collect: back aboard, with what is left of the battery
            track = self.uavs[uav_index(event.entity)]
            track.energy = clean_energy(float(d["energy_left"]))
            self._end(track, event.time, "stowed")
        elif kind == "fault" and event.entity == "carrier":  # a breakdown: it stands
            self.broken_since = event.time
            self.phase_before, self.phase = self.phase, "stopped"
        elif kind == "repaired":
            if self.broken_since is not None:
                self.leg_paused += event.time - self.broken_since
                self.phase = self.phase_before
            self.broken_since = None
        elif kind == "fault" and d.get("fault") == "launch_failure":
            track = self.uavs[uav_index(event.entity)]
            track.energy = 0.0
            self._end(track, event.time, "lost")
        elif kind == "aborted":
            track = self.uavs[uav_index(event.entity)]
            track.position = _xyz(d["position"])
            self._end(track, event.time, "lost")
        elif kind == "end":
            self.phase = "done"
        self._pending_ns = ns
