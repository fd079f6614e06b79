"""Datasets larger than memory: the driver plans without keeping pixels, workers read by id."""

import os
import weakref
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from folder_pairs import folder_suite_table, write_folder_pairs

import fusebench
from fusebench.bench import parse_suite, run_suite
from fusebench.bench.loading import DatasetReader
from fusebench.bench.plan import build_plan, pending_chunks, sample_digest
from fusebench.bench.work import run_chunk
from fusebench.images import output_image, write_image

IDS = [f"p{index}" for index in range(8)]
DATA = Path(__file__).parent / "data"


def pair(sample_id, size=16):
    rng = np.random.default_rng(int(sample_id[1:]))
    return [rng.integers(0, 256, (size, size)).astype(float) for _ in range(2)]


@pytest.fixture
def tracked(scoped_registries):
    """A generated dataset that records, as it makes each sample, how many earlier ones live."""
    arrays, alive_before = [], []

    @fusebench.register_dataset("t_tracked_pairs", has_reference=False)
    def tracked_pairs():
        """Random pairs whose arrays are watched (test plugin)."""
        for sample_id in IDS:
            alive_before.append(sum(ref() is not None for ref in arrays))
            sources = pair(sample_id)
            arrays.extend(weakref.ref(source) for source in sources)
            yield fusebench.Sample(sample_id, sources)

    return arrays, alive_before


def suite_of(dataset, **selection):
    return parse_suite(
        {
            "suite": {"metrics": ["mse_sources", "en"]},
            "datasets": [{**dataset, **selection}],
            "algorithms": [{"name": "average"}, {"name": "maximum"}],
        }
    )


def test_the_driver_plans_holding_one_sample_at_a_time(tracked):
    arrays, alive_before = tracked
    plan = build_plan(suite_of({"name": "t_tracked_pairs"}))
    assert [sample.id for sample in plan.samples] == IDS
    assert len(plan.rows) == len(IDS) * 2 * 2
    # each sample's two sources are dropped once the next one is made: at most one sample lives
    assert alive_before == [0] + [2] * (len(IDS) - 1)
    assert sum(ref() is not None for ref in arrays) == 0  # the plan holds no pixels


def test_a_selection_streams_too(tracked):
    arrays, alive_before = tracked
    plan = build_plan(suite_of({"name": "t_tracked_pairs"}, exclude=["p0"], limit=3))
    assert [sample.id for sample in plan.samples] == ["p1", "p2", "p3"]
    # samples left out are dropped too: at most the last one planned and the last one read live
    assert max(alive_before) == 4 and sum(ref() is not None for ref in arrays) == 0


def test_a_generated_dataset_is_read_in_one_pass_for_ids_in_order(scoped_registries):
    made = Counter()

    @fusebench.register_dataset("t_counted_pairs", has_reference=False)
    def counted_pairs():
        """Random pairs, counted as they are made (test plugin)."""
        for sample_id in IDS:
            made[sample_id] += 1
            yield fusebench.Sample(sample_id, pair(sample_id))

    reader = DatasetReader(suite_of({"name": "t_counted_pairs"}).datasets[0])
    for sample_id in ("p1", "p4", "p7"):  # a worker's ids come in the dataset's order
        assert reader.read(sample_id).id == sample_id
    assert made == Counter(IDS)  # every sample made once, none twice
    assert reader.read("p2").id == "p2"  # an id behind: the dataset starts again
    assert made == Counter(IDS) + Counter(["p0", "p1", "p2"])
    with pytest.raises(fusebench.FuseBenchError, match="has no sample p9"):
        reader.read("p9")
    assert reader.read("p0").id == "p0"  # and goes on after a missing id


@pytest.fixture
def pairs_folder(tmp_path):
    for sample_id in IDS:
        for role, source in zip(("ir", "vi"), pair(sample_id, 24)):
            write_image(tmp_path / role / f"{sample_id}.png", source)
    return {"name": "folder", "root": str(tmp_path), "sources": ["ir/*.png", "vi/*.png"]}


def test_a_worker_reads_a_folder_sample_alone(pairs_folder, monkeypatch):
    import fusebench.datasets.folder as folder_module

    read = []
    reading = folder_module.read_image
    monkeypatch.setattr(
        folder_module, "read_image", lambda path: read.append(path) or reading(path)
    )
    suite = suite_of(pairs_folder)
    reader = DatasetReader(suite.datasets[0])
    assert read == []  # listing reads no image
    sample = reader.read("p5")
    assert [path.as_posix().rsplit("/", 2)[-2:] for path in read] == [
        ["ir", "p5.png"],
        ["vi", "p5.png"],
    ]
    assert sample_digest(sample) == sample_digest(
        next(
            s for s in fusebench.load_dataset("folder", **suite.datasets[0].params) if s.id == "p5"
        )
    )


def test_a_chunk_s_scores_are_those_computed_directly(pairs_folder):
    suite = suite_of(pairs_folder, samples=["p2", "p6"])
    chunks = pending_chunks(build_plan(suite), suite, set(), {}, "/nonexistent", workers=1)
    assert [chunk.sample_id for chunk in chunks] == ["p2", "p6"]
    for chunk in chunks:
        results = list(run_chunk(chunk))
        sources = pair(chunk.sample_id, 24)
        for task, result in zip(chunk.tasks, results):
            fused = output_image(fusebench.fuse(sources, task.label), 255.0, "image")
            assert [s.value for s in result.scores] == [
                fusebench.score(job.metric.name, fused, sources=sources, data_range=255.0)
                for job in task.scores
            ]


def test_the_listed_reader_reports_a_changed_sample(pairs_folder):
    suite = suite_of(pairs_folder)
    reader = DatasetReader(suite.datasets[0])
    write_image(f"{pairs_folder['root']}/vi/p3.png", np.zeros((20, 24)))  # now of another size
    with pytest.raises(fusebench.InputError, match="sample p3: size mismatch in p3"):
        reader.read("p3")


LOGGED = '''
import os

import numpy as np

import fusebench

LOG = {log!r}


def read(sample_id, problems):
    with open(LOG, "a") as log:
        log.write(f"{{os.getpid()}} {{sample_id}}\\n")
    rng = np.random.default_rng(int(sample_id[1:]))
    return fusebench.Sample(sample_id, [rng.integers(0, 256, (16, 16)).astype(float) for _ in "ab"])


@fusebench.register_dataset("t_logged_pairs", has_reference=False)
def logged_pairs(count: int = 6):
    """Pairs read one at a time, every read logged with the process (test plugin)."""
    return fusebench.ListedSamples([f"p{{i}}" for i in range(count)], read, "t_logged_pairs")
'''


@pytest.mark.slow
@pytest.mark.parametrize("scheduler", ["local", "dask-local"])
def test_workers_read_their_samples_by_id_and_a_rerun_reads_none(
    tmp_path, scoped_registries, scheduler
):
    if scheduler != "local":
        pytest.importorskip("distributed")
    plugin, log = tmp_path / "logged.py", tmp_path / "reads.log"
    plugin.write_text(LOGGED.format(log=str(log)))
    suite = parse_suite(
        {
            "suite": {"metrics": ["mse_sources"], "plugins": [str(plugin)]},
            "datasets": [{"name": "t_logged_pairs", "count": 6, "exclude": ["p0"]}],
            "algorithms": [{"name": "average"}],
        }
    )
    first = run_suite(suite, run_dir=tmp_path / "run", workers=2, scheduler=scheduler)
    assert first.ok and list(first.results["sample"]) == ["p1", "p2", "p3", "p4", "p5"]
    reads = [line.split() for line in log.read_text().splitlines()]
    driver = [sample for pid, sample in reads if int(pid) == os.getpid()]
    workers = [sample for pid, sample in reads if int(pid) != os.getpid()]
    assert driver == [f"p{i}" for i in range(6)]  # the driver reads each sample once, to plan
    assert sorted(workers) == ["p1", "p2", "p3", "p4", "p5"]  # each worker reads only its own
    log.unlink()
    again = run_suite(suite, run_dir=tmp_path / "run", workers=2, scheduler=scheduler)
    assert again.tasks_computed == 0
    assert list(again.results["value"]) == list(first.results["value"])
    assert sorted(line.split()[1] for line in log.read_text().splitlines()) == [
        f"p{i}" for i in range(6)
    ]  # planning only: no worker read a sample


def test_a_listed_read_that_exits_is_one_error_naming_the_dataset(scoped_registries):
    def read(sample_id, problems):
        raise SystemExit(3)

    @fusebench.register_dataset("t_exiting_pairs", has_reference=False)
    def exiting_pairs():
        """Pairs whose reading calls sys.exit (test plugin)."""
        return fusebench.ListedSamples(["p0", "p1"], read, "t_exiting_pairs")

    reader = DatasetReader(suite_of({"name": "t_exiting_pairs"}).datasets[0])
    with pytest.raises(fusebench.PluginError) as info:
        reader.read("p1")
    assert str(info.value) == (
        "dataset plugin t_exiting_pairs:default failed reading sample p1: it called sys.exit(3)"
    )


@pytest.mark.slow
def test_a_folder_suite_scores_what_it_scored_when_the_driver_sent_the_pixels(tmp_path):
    """``data/folder_scores.csv``: this suite's results from fusebench before datasets streamed.

    Made by commit 657dc33 (the driver then held every sample and sent its pixels to the local
    workers), with ``folder_pairs.py`` and ``run_suite(..., workers=2)``.
    """
    write_folder_pairs(tmp_path / "data")
    suite = parse_suite(folder_suite_table(tmp_path / "data"))
    summary = run_suite(suite, run_dir=tmp_path / "run", workers=2, progress=False)
    before = pd.read_csv(DATA / "folder_scores.csv", keep_default_na=False)
    now = summary.results[list(before.columns)]
    assert len(before) == 24
    # read back from full-precision CSV, equal floats are equal bit for bit
    pd.testing.assert_frame_equal(now, before, check_exact=True)


def test_a_loader_that_builds_a_list_and_rejects_samples_still_works(scoped_registries):
    from fusebench.bench.selection import SampleSelection, SelectedSamples
    from fusebench.datasets.problems import Problems

    @fusebench.register_dataset("t_list_set", has_reference=False)
    def list_set():
        """A list of pairs, p1 rejected (test plugin in the style of earlier loaders)."""
        problems, samples = Problems(), []
        for sample_id in ("p0", "p1", "p2"):
            if sample_id == "p1":
                problems.add("p1: unreadable", sample=sample_id)
            else:
                samples.append(fusebench.Sample(sample_id, pair(sample_id)))
        problems.raise_if_any("t_list_set", "here", samples)
        return samples

    selected = SelectedSamples("t_list_set", {}, SampleSelection(skip_invalid=True))
    assert [sample.id for sample in selected] == ["p0", "p2"]
    assert selected.skipped == {"p1": ["p1: unreadable"]}
    with pytest.raises(fusebench.InputError) as info:
        fusebench.load_dataset("t_list_set")
    assert [sample.id for sample in info.value.accepted] == ["p0", "p2"]
