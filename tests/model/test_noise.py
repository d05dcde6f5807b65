"""Noise factors: requested mean and cv, reproducible draws, common random numbers."""

from __future__ import annotations

import numpy as np
import pytest

from dessim.errors import InputError
from dessim.noise import (
    TRUNCNORM_MAX_CV,
    FactorDistribution,
    NoiseSpec,
    draw_block,
    draw_factors,
    noise_from_mapping,
)
from dessim.scenario import load_scenario
from dessim.simulation import simulate
from planners import make_plan
from tests.helpers import FIG7

SAMPLES = 400_000


@pytest.mark.parametrize("dist", ["truncnorm", "lognormal", "uniform", "gamma"])
@pytest.mark.parametrize("cv", [0.05, 0.2, 0.3])
def test_factor_has_mean_one_and_the_requested_cv(dist: str, cv: float) -> None:
    """Tolerance: the mean within 5 standard errors (cv/sqrt(n) ≈ 5e-4 at cv 0.3), the
    sample cv within 3 % of the target (its sampling error is < 0.5 % here)."""
    rng = np.random.default_rng(12345)
    sample = FactorDistribution(dist, cv).sample(rng, (SAMPLES,))  # type: ignore[arg-type]
    assert abs(sample.mean() - 1.0) < 5.0 * cv / np.sqrt(SAMPLES)
    assert sample.std(ddof=1) == pytest.approx(cv, rel=0.03)
    assert sample.min() > 0.0


def test_truncnorm_stays_within_three_sigma() -> None:
    cv = 0.3
    sample = FactorDistribution("truncnorm", cv).sample(np.random.default_rng(1), (100_000,))
    assert sample.min() > 0.0 and sample.max() < 2.0
    assert abs(sample.mean() - 1.0) < 0.005
    assert pytest.approx(0.3289, abs=1e-3) == TRUNCNORM_MAX_CV


def test_fixed_and_zero_cv_draw_nothing() -> None:
    rng = np.random.default_rng(7)
    state = rng.bit_generator.state
    assert (FactorDistribution("fixed", value=1.2).sample(rng, (3,)) == 1.2).all()
    assert (FactorDistribution("lognormal", 0.0).sample(rng, (3,)) == 1.0).all()
    assert rng.bit_generator.state == state


NOISE = noise_from_mapping(
    {
        "carrier_speed": {"dist": "truncnorm", "cv": 0.1},
        "uav_speed": {"dist": "truncnorm", "cv": 0.1},
        "unload_time": {"dist": "lognormal", "cv": 0.2},
    },
    "test",
)


def test_block_shape_and_order() -> None:
    block = draw_block(NOISE, np.random.default_rng(3), 256, 6)
    assert block.leg.shape == block.flight.shape == block.unload.shape == (256, 6)
    row = block.row(5)
    assert (row.leg == block.leg[5]).all() and (row.unload == block.unload[5]).all()


def test_same_seed_same_outcome_different_seed_different_outcome() -> None:
    scenario = load_scenario(FIG7)
    plan = make_plan(scenario, "nearest").plan

    def run(seed: int) -> float:
        factors = draw_factors(NOISE, np.random.default_rng(seed), scenario.task_count)
        return simulate(scenario, plan, factors).makespan

    assert run(1) == run(1)
    assert len({run(seed) for seed in range(5)}) == 5


def test_bad_noise_is_refused() -> None:
    with pytest.raises(InputError, match=r"carrier_speed\.dist: unknown distribution 'lognorm'"):
        noise_from_mapping({"carrier_speed": {"dist": "lognorm", "cv": 0.1}}, "n.yaml")
    with pytest.raises(InputError, match="did you mean 'lognormal'"):
        noise_from_mapping({"carrier_speed": {"dist": "lognorm", "cv": 0.1}}, "n.yaml")
    with pytest.raises(InputError, match=r"uav_speed\.cv"):
        noise_from_mapping({"uav_speed": {"dist": "uniform", "cv": -1}}, "n.yaml")
    with pytest.raises(InputError, match="truncnorm needs cv"):
        noise_from_mapping({"uav_speed": {"dist": "truncnorm", "cv": 0.5}}, "n.yaml")
    with pytest.raises(InputError, match=r"n\.yaml: wind: unknown key"):
        noise_from_mapping({"wind": {"dist": "uniform", "cv": 0.1}}, "n.yaml")


def test_noise_spec_round_trip() -> None:
    assert noise_from_mapping(NOISE.to_dict(), "x") == NOISE
    assert NoiseSpec().is_deterministic and not NOISE.is_deterministic


def test_the_truncation_constant_equals_scipys() -> None:
    from scipy.special import ndtr

    from dessim.noise import _PHI_TRUNCATION, TRUNCATION

    assert float(ndtr(TRUNCATION)) == _PHI_TRUNCATION


def test_the_later_sources_leave_the_first_draws_unchanged() -> None:
    """Service times, the return leg and the legs past m are drawn after legs, flights and
    unloads, so those three are what a generator drawing only them gives (golden runs)."""
    from dessim.noise import FactorDistribution, NoiseSpec

    spec = NoiseSpec(
        carrier_speed=FactorDistribution("lognormal", 0.1),
        uav_speed=FactorDistribution("gamma", 0.2),
        unload_time=FactorDistribution("uniform", 0.1),
        service_time=FactorDistribution("lognormal", 0.3),
    )
    block = draw_block(spec, np.random.default_rng(9), 4, 5)
    rng = np.random.default_rng(9)
    for name, source in (
        ("leg", "carrier_speed"),
        ("flight", "uav_speed"),
        ("unload", "unload_time"),
    ):
        assert np.array_equal(getattr(block, name), getattr(spec, source).sample(rng, (4, 5)))
    assert np.array_equal(block.service, spec.service_time.sample(rng, (4, 5)))
    assert np.array_equal(block.return_leg, spec.carrier_speed.sample(rng, (4,)))
    extra = spec.carrier_speed.sample(rng, (4, 5))
    assert block.extra_leg is None  # deferred: drawn when a plan with > m stops needs it
    assert block.row(2).leg_factor(6) == extra[2, 1]
    assert np.array_equal(block.rows(1, 3).leg_column(7), extra[1:3, 2])
    assert np.array_equal(block.extra_leg_array(), extra)
    assert "service_time" not in NoiseSpec().to_dict()
    assert spec.to_dict()["service_time"] == {"dist": "lognormal", "cv": 0.3}
