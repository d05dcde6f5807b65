"""Fuzzing the study file: whatever a study file holds, ``dessim study`` exits 0 or 2, never 1.

Hypothesis writes study files against the paper's Figure 7 scenario: valid ones
(tiny replication counts, so they run in a moment) and broken ones, each a
valid study with one part replaced by garbage: the whole float range (1e308,
-0.0, infinities, NaN), integers far past 64 bits, unicode names, nested lists
and mappings, wrong types, unknown keys, missing keys, or text that is not
YAML at all. Each file is run through the command line (``dessim.cli.main``)
with stderr captured: bad input is one ``error: …`` line and exit status 2, and
no traceback or "internal error" ever appears.

``DESSIM_FUZZ_EXAMPLES`` sets the number of examples (default 25, about 20 s
on 2 cores), e.g. ``DESSIM_FUZZ_EXAMPLES=2000 pytest tests/studies/test_fuzz_studies.py``
for a long local run.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dessim.cli import main
from tests.helpers import FIG7

EXAMPLES = int(os.environ.get("DESSIM_FUZZ_EXAMPLES", "25"))

#: Floats across the whole range, with the edges named.
FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, -0.0, 0.0, 5e-324, 1e-300, 0.5, 7.0, 15.0]),
)
INTS = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, -1, 2**63 - 1, 2**63, 2**64, 10**18, 10**30, 10**400, -(10**400)]),
)
TEXT = st.one_of(
    st.text(max_size=30),
    st.sampled_from(
        ["", "nearest", "tsp", "lee2016", "ünïcødé-名前", "..", "a/b", "tcp://", "local"]
    ),
)
SCALARS = st.one_of(st.none(), st.booleans(), INTS, FLOATS, TEXT)
GARBAGE = st.recursive(
    SCALARS,
    lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(TEXT, children, max_size=4)
    ),
    max_leaves=12,
)

PLANNERS = st.one_of(
    st.sampled_from(["nearest", "lee2016", "tsp"]),
    st.fixed_dictionaries(
        {"name": st.sampled_from(["nearest", "lee2016", "tsp"])},
        optional={
            "params": st.fixed_dictionaries({}, optional={"margin": st.one_of(FLOATS, GARBAGE)}),
            "label": st.one_of(TEXT, st.sampled_from(["a", "b", "lee-m5"])),
        },
    ),
)
SWEEP_PATHS = st.sampled_from(
    [
        "uav.range",
        "carrier.unload_time",
        "carrier.unload",
        "params.margin",
        "noise.uav_speed.cv",
        "noise.carrier_speed.dist",
        "uav.bogus",
        "params.nothing",
        "noise.x.cv",
    ]
)
SWEEP_VALUES = st.one_of(
    st.lists(st.one_of(st.sampled_from([7, 10, 15.0, 0.05, 0.1, "per_uav"]), SCALARS), max_size=3),
    SCALARS,
)
NOISE = st.one_of(
    st.none(),
    st.just({"uav_speed": {"dist": "truncnorm", "cv": 0.1}}),
    st.dictionaries(
        st.sampled_from(["uav_speed", "carrier_speed", "unload_time", "other"]),
        st.one_of(
            st.fixed_dictionaries(
                {"dist": st.sampled_from(["truncnorm", "lognormal", "uniform", "none", "zzz"])},
                optional={"cv": FLOATS, "value": FLOATS},
            ),
            GARBAGE,
        ),
        max_size=2,
    ),
)


@st.composite
def study_mappings(draw: st.DrawFn) -> dict[str, Any]:
    """A valid-looking study (tiny replications), then perhaps one part broken."""
    study: dict[str, Any] = {
        "name": draw(st.sampled_from(["fuzz", "fuzz-1", "f.z"])),
        "scenario": str(FIG7),
        "planners": draw(st.lists(PLANNERS, min_size=1, max_size=2)),
        "replications": draw(st.integers(min_value=1, max_value=3)),
    }
    if draw(st.booleans()):
        study["sweep"] = draw(st.dictionaries(SWEEP_PATHS, SWEEP_VALUES, max_size=2))
    if draw(st.booleans()):
        study["noise"] = draw(NOISE)
    if draw(st.booleans()):
        study["seed"] = draw(INTS)
    if draw(st.booleans()):
        study["traces"] = {"replications": draw(st.lists(INTS, max_size=2))}
    if draw(st.booleans()):
        study["engine"] = draw(st.sampled_from(["simpy", "batch", "other"]))
    if draw(st.booleans()):
        study["set"] = draw(
            st.dictionaries(
                st.sampled_from(["uav.range", "uav.battery", "x.y"]), SCALARS, max_size=1
            )
        )
    mutation = draw(st.sampled_from(["none", "replace", "delete", "add"]))
    if mutation == "replace":
        study[draw(st.sampled_from(sorted(study)))] = draw(GARBAGE)
    elif mutation == "delete":
        del study[draw(st.sampled_from(sorted(study)))]
    elif mutation == "add":
        study[draw(TEXT)] = draw(GARBAGE)
    return study


FILES = st.one_of(
    study_mappings().map(lambda study: yaml.safe_dump(study, allow_unicode=True)),
    st.text(max_size=200),  # anything at all, YAML or not
    st.sampled_from(["", "- a\n- b\n", "a: [1, 2\n", "seed: 1" + "0" * 5000 + "\n", "\x00\x01"]),
)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(text=FILES)
def test_any_study_file_exits_0_or_2_without_a_traceback(text: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "study.yaml"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(
                ["study", str(path), "--out", str(Path(folder) / "out"), "--workers", "1"]
            )
        output = err.getvalue()
    assert status in (0, 2), (status, output, text)
    assert "Traceback" not in output and "internal error" not in output, (output, text)
    if status == 2:
        errors = [line for line in output.splitlines() if line.startswith("error: ")]
        assert len(errors) == 1 and output.strip().splitlines()[-1] == errors[0], (output, text)
