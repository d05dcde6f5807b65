"""The study grid: chunks of blocks, draws that do not depend on counts, progress lines."""

from __future__ import annotations

import io
import time
from pathlib import Path

import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from studies.grid import BLOCK_SIZE, block_count, block_rows, chunk_blocks
from studies.progress import Progress
from studies.runner import run_study
from studies.spec import study_from_mapping
from tests.helpers import FIG7

SCENARIO = FIG7


@settings(max_examples=60, deadline=None)
@given(
    pairs=st.sets(st.tuples(st.integers(0, 5), st.integers(0, 9)), max_size=40),
    per_chunk=st.integers(1, 5),
)
def test_chunks_cover_the_missing_blocks_once_in_runs_of_one_cell(
    pairs: set[tuple[int, int]], per_chunk: int
) -> None:
    chunks = chunk_blocks(pairs, per_chunk)
    covered = [(cell, block) for cell, blocks in chunks for block in blocks]
    assert sorted(covered) == sorted(pairs)
    for _, blocks in chunks:
        assert 1 <= len(blocks) <= per_chunk
        assert list(blocks) == list(range(blocks[0], blocks[-1] + 1))


def test_block_counts() -> None:
    assert block_count(1) == 1 and block_count(BLOCK_SIZE) == 1 and block_count(257) == 2
    assert block_rows(1000, 3) == 1000 - 3 * BLOCK_SIZE and block_rows(1000, 0) == BLOCK_SIZE


def test_a_replication_draws_the_same_whatever_the_replication_count(tmp_path: Path) -> None:
    def runs(replications: int) -> pd.DataFrame:
        spec = study_from_mapping(
            {
                "name": "count",
                "scenario": str(SCENARIO),
                "planners": ["nearest"],
                "sweep": {"uav.range": [10, 20]},
                "noise": {"uav_speed": {"dist": "gamma", "cv": 0.2}},
                "replications": replications,
                "seed": 3,
            },
            "<count>",
        )
        out = tmp_path / str(replications)
        run_study(spec, out, workers=1, report=False, progress=False)
        return pd.read_parquet(out / "runs.parquet")

    few, many = runs(30), runs(BLOCK_SIZE + 20)
    shared = many[many.replication < 30].reset_index(drop=True)
    pd.testing.assert_frame_equal(few, shared, check_exact=True)
    assert few["makespan"].nunique() > 1


def test_no_time_left_is_shown_until_one_block_per_worker_has_finished() -> None:
    stream = io.StringIO()
    meter = Progress("demo", total=10_000, stream=stream, settle=512)
    meter.update(256)
    assert meter.left() is None and not meter.line().endswith(" left")
    meter.update(256)  # settled: the rate is measured from here on
    assert meter.left() is None
    time.sleep(0.01)
    meter.update(512)
    left = meter.left()
    assert left is not None and left > 0 and meter.line().endswith(" left")


def test_plain_progress_lines_and_the_final_summary() -> None:
    stream = io.StringIO()  # not a terminal: plain lines
    meter = Progress("demo", total=400, done=100, stream=stream)
    meter.update(300)
    meter.close(meter.summary("results/demo/report.md"))
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("demo: 400/400 runs (100%), ")
    assert lines[0].endswith(" runs/s")  # no estimate from a single update
    assert lines[-1].startswith("demo: 300 runs in ")
    assert lines[-1].endswith("(100 from an earlier run); results in results/demo/report.md")
