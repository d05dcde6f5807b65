"""Seeded random scenarios for tests, benchmarks and examples.

Tasks are uniform in a square field of side ``size`` metres with heights
uniform in [0, height]; the carrier and UAV parameters default to the paper's
Figure 7 values (v_C^max 15 m/s, a_C 10 m/s², ω_C 3 rad/s, τ 4 s, v_R 1 m/s).
The range defaults to the larger of 15 m and 1.2 × the highest task, so every
task is reachable.
"""

from __future__ import annotations

import numpy as np

from dessim.scenario import BatteryModel, CarrierSpec, Scenario, UAVSpec, UnloadMode


def random_scenario(
    task_count: int,
    seed: int,
    *,
    size: float = 100.0,
    height: float = 30.0,
    range_: float | None = None,
    unload: UnloadMode = "per_stop",
    battery: BatteryModel = "distance",
    max_speed: float = 15.0,
    acceleration: float = 10.0,
    turn_rate: float = 3.0,
    unload_time: float = 4.0,
    uav_speed: float = 1.0,
) -> Scenario:
    """A reproducible scenario of ``task_count`` tasks; the carrier starts at the field's corner."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, size, size=(task_count, 2))
    z = rng.uniform(0.0, height, size=task_count)
    reach = range_ if range_ is not None else max(15.0, 1.2 * float(z.max(initial=0.0)))
    tasks = tuple((float(x), float(y), float(h)) for (x, y), h in zip(xy, z, strict=True))
    carrier = CarrierSpec(
        start=(0.0, 0.0),
        heading=0.0,
        max_speed=max_speed,
        acceleration=acceleration,
        turn_rate=turn_rate,
        unload_time=unload_time,
        unload=unload,
        uavs=task_count,
    )
    uav = UAVSpec(speed=uav_speed, range=reach, battery=battery)
    return Scenario(f"random-m{task_count}-s{seed}", carrier, uav, tasks)
