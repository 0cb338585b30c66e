"""The render job: sample index -> seed -> scene -> render -> labels -> sample folder.

This module runs a job: the run folder, shards, locks, resume, retries, and the processes that
render (in this process, a local worker pool, or Ray actors), each holding one
`worker.RenderWorker`, which renders one sample at a time.

A run folder holds `config.yaml` (the resolved configuration; a rerun with another one is refused),
one folder per finished sample (written under a temporary name, then renamed, so a sample folder
exists only when complete), and per job `manifest-<shard>.jsonl` / `failures-<shard>.jsonl`
(timings, host and versions live there, never in sample files). Everything that decides a
sample's bytes derives from (run seed, index), so any sample can be re-rendered alone, shards never
overlap, and a killed job resumes by rendering what is missing.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from synthglass import atomic, family_config
from synthglass.errors import UserError
from synthglass.formats.native import FORMAT, temporary_folders
from synthglass.identity import config_digest, differences
from synthglass.job.pool import StallRule, WorkerPool, WorkersLost
from synthglass.job.worker import (
    TEMPLATE_WARMUP_SCENES, RenderSettings, RenderWorker, warmup_plan, write_plan,
)
from synthglass.labels.compute import LABEL_RULE
from synthglass.render.scene_spec import IMAGE_METHOD, INTEGRATOR
from synthglass.render.variant import select_variant


@dataclass(frozen=True)
class Shard:
    """Shard `index` of `count`: the sample indices i with i % count == index."""

    index: int = 0
    count: int = 1

    @classmethod
    def parse(cls, text: str) -> "Shard":
        try:
            index_text, count_text = text.split("/")
            shard = cls(int(index_text), int(count_text))
        except ValueError:
            raise UserError(f"--shard must look like i/K (e.g. 0/4), got {text!r}") from None
        if shard.count < 1 or not 0 <= shard.index < shard.count:
            raise UserError(f"--shard {text}: need 0 <= i < K, got i={shard.index}, K={shard.count}")
        return shard

    @property
    def tag(self) -> str:
        return f"{self.index}-of-{self.count}"

    def indices(self, n: int) -> range:
        return range(self.index, n, self.count)


# A worker process is replaced after this many samples, so that a long job's memory stays flat (a
# worker grows by about 30 MiB per 100 samples: BENCHMARKS.md, "Soak"), while its start-up (imports,
# template, kernels from the disk cache, the guide pass's recording, OIDN's set-up) is paid rarely.
SAMPLES_PER_WORKER = 200


@dataclass
class RenderJob:
    """One invocation of `synthglass render`."""

    scene_file: Path
    out: Path
    n: int
    seed: int = 0
    settings: RenderSettings = field(default_factory=RenderSettings)
    variant: str | None = None
    workers: int = 1
    shard: Shard = field(default_factory=Shard)
    progress: bool = True
    backend: str = "local"
    ray_address: str | None = None
    threads: int | None = None
    samples_per_worker: int = SAMPLES_PER_WORKER
    stall_timeout: float | None = None  # seconds without a result before a worker counts as stalled


def run_config(job: RenderJob, family) -> dict:
    """The resolved configuration saved as config.yaml; its hash identifies the run. The scene is
    `family_config.config_identity`: fields added later are written only where they leave their
    defaults, so that runs made before they existed can still be resumed."""
    return {
        "format": FORMAT,
        "labels": LABEL_RULE,
        "seed": job.seed,
        "render": {
            "method": IMAGE_METHOD,
            "width": job.settings.width,
            "height": job.settings.height,
            "spp": job.settings.spp,
            **job.settings.integrator_record(),
            "integrator": INTEGRATOR,
            "save_scene": job.settings.save_scene,
            "denoise": job.settings.denoise,
        },
        "scene": family_config.config_identity(family),
    }


def config_hash(config: dict) -> str:
    return config_digest(config, compact=False)  # the spelling every run's meta.json records


def _differences(old, new) -> list[str]:
    return [f"{key}: {was!r} in the run, {now!r} now" for key, was, now in differences(old, new)]


def prepare_run_folder(out: Path, config: dict) -> None:
    """Create the run folder with config.yaml, or check that an existing run has the same config."""
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is an existing file, not a folder")
    saved = out / "config.yaml"
    if saved.is_file():
        try:
            old = yaml.safe_load(saved.read_text())
        except yaml.YAMLError as error:
            raise UserError(f"{saved} is not valid YAML ({error.__class__.__name__}); not touching this run")
        diffs = _differences(old, config)
        if diffs:
            shown = "; ".join(diffs[:3]) + (f"; and {len(diffs) - 3} more" if len(diffs) > 3 else "")
            raise UserError(f"{out} was rendered with a different configuration ({shown}): use another --out")
        return
    if out.is_dir() and any(p.name[:1] != "." for p in out.iterdir()):
        raise UserError(f"--out {out} is a non-empty folder without config.yaml: not a synthglass run")
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(saved, yaml.safe_dump(config, sort_keys=True))


def finished_indices(out: Path) -> set[int]:
    """Indices whose sample folder exists (folders appear only when complete)."""
    if not out.is_dir():
        return set()
    return {int(p.name) for p in out.iterdir() if p.is_dir() and len(p.name) == 6 and p.name.isdigit()}


# ----------------------------------------------------------------------------- the job


class _RunLock:
    """Keeps two jobs from rendering the same samples into one folder at the same time.

    An unsharded job holds the run lock exclusively; a shard holds it shared plus its own shard
    lock exclusively, so the shards of one array never block each other but the same shard twice,
    or an unsharded job beside shards, is refused. (flock: released by the kernel on kill -9.)
    """

    def __init__(self, out: Path, shard: Shard):
        self.out, self.shard, self.handles = out, shard, []

    def __enter__(self):
        import fcntl

        run_mode = fcntl.LOCK_EX if self.shard.count == 1 else fcntl.LOCK_SH
        wanted = [(self.out / ".lock", run_mode)]
        if self.shard.count > 1:
            wanted.append((self.out / f".lock-{self.shard.tag}", fcntl.LOCK_EX))
        for path, mode in wanted:
            handle = open(path, "a")
            try:
                fcntl.flock(handle, mode | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                self.__exit__()
                what = "this run" if self.shard.count == 1 else f"shard {self.shard.index}/{self.shard.count}"
                raise UserError(f"another job is rendering {what} into {self.out}; wait for it or use another --out")
            self.handles.append(handle)
        return self

    def __exit__(self, *exc_info):
        for handle in self.handles:
            handle.close()
        self.handles = []


def _remove_stale_temporaries(out: Path) -> None:
    """Delete half-written samples of dead jobs on this host (ours are named by host and pid)."""
    host = socket.gethostname()
    for path, writer_host, pid in temporary_folders(out):
        if writer_host != host or pid is None:
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(path, ignore_errors=True)
        except PermissionError:
            pass


def _append_jsonl(path: Path, record: dict) -> None:
    with open(path, "a") as handle:
        handle.write(json.dumps(record, sort_keys=True) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def validate_job(job: RenderJob):
    """Check everything about a job before anything is written; returns the loaded family."""
    if job.n < 1:
        raise UserError(f"--n must be at least 1, got {job.n}")
    if job.workers < 1:
        raise UserError(f"--workers must be at least 1, got {job.workers}")
    if job.samples_per_worker < 1:
        raise UserError(f"--samples-per-worker must be at least 1, got {job.samples_per_worker}")
    if job.stall_timeout is not None and not job.stall_timeout > 0:
        raise UserError(f"--stall-timeout must be a positive number of seconds, got {job.stall_timeout}")
    job.settings.validate()
    if job.out.exists() and not job.out.is_dir():
        raise UserError(f"--out {job.out} is an existing file, not a folder")
    return family_config.load_family(job.scene_file)


def run_job(job: RenderJob) -> int:
    """Render the missing samples of `job`; returns the exit status (1 when failures remain)."""
    family = validate_job(job)
    config = run_config(job, family)
    sha = config_hash(config)

    # Select in the parent too: a bad --variant is refused before the run folder is touched.
    if job.backend not in ("local", "ray"):
        raise UserError(f"--backend must be local or ray, got {job.backend!r}")
    if job.backend == "ray":
        import_ray()
    cores = os.cpu_count() or 1
    threads = job.threads or max(1, cores // job.workers)
    variant = select_variant(job.variant, threads=threads if job.workers == 1 else 1)

    prepare_run_folder(job.out, config)
    with _RunLock(job.out, job.shard):
        _remove_stale_temporaries(job.out)
        done = finished_indices(job.out)
        todo = [i for i in job.shard.indices(job.n) if i not in done]
        manifest = job.out / f"manifest-{job.shard.tag}.jsonl"
        failures_file = job.out / f"failures-{job.shard.tag}.jsonl"
        skipped = len(job.shard.indices(job.n)) - len(todo)
        if skipped:
            print(f"resuming: {skipped} samples already in {job.out}, {len(todo)} to render", file=sys.stderr)
        start = time.perf_counter()
        try:
            failed = _render_indices(job, family, variant, threads, todo, sha, manifest, failures_file)
        except WorkersLost as lost:
            left = len(set(todo) - finished_indices(job.out))
            print(f"synthglass render: stopped: {lost}; {left} of {len(todo)} samples not rendered, the others "
                  f"are kept: rerun the same command to resume", file=sys.stderr)
            return 1
        elapsed = time.perf_counter() - start
    rendered = len(todo) - len(failed)
    rate = rendered / elapsed if elapsed > 0 else 0.0
    per_sample = f", {elapsed / rendered:.1f} s per sample" if rendered else ""  # 0.01 samples/s says little
    print(
        f"rendered {rendered} samples in {elapsed:.1f} s ({rate:.2f} samples/s{per_sample}) into {job.out}"
        f" [{variant}, {job.settings.width}x{job.settings.height}, {job.settings.spp} spp]"
        + (f"; {len(failed)} failed, see {failures_file.name}" if failed else "")
    )
    return 1 if failed else 0


def _render_indices(job, family, variant, threads, todo, sha, manifest, failures_file) -> list[int]:
    """Render `todo`, retrying each failure once; returns the indices that still failed."""
    from tqdm import tqdm

    out, seed, settings = str(job.out), job.seed, job.settings
    pending = list(todo)
    with tqdm(total=len(todo), unit="sample", disable=not job.progress or not todo, dynamic_ncols=True) as bar, \
            _executor(job, family, variant, threads, len(todo)) as submit:
        for attempt in (1, 2):
            retry = []
            for record in submit([(out, i, seed, settings, sha) for i in pending]):
                if "fatal" in record:
                    raise UserError(record["fatal"] + "; free space and rerun the same command to resume")
                if "error" in record:
                    record["attempt"] = attempt
                    _append_jsonl(failures_file, record)
                    retry.append(record["index"])
                    tqdm.write(f"sample {record['index']} failed (attempt {attempt}): {record['error']}")
                    continue
                _append_jsonl(manifest, record)
                bar.update(1)
            pending = retry
            if not pending:
                break
    return pending


def _lost_worker_record(task: tuple, reason: str) -> dict:
    """The failure record of a sample whose worker process died or stalled under it."""
    index = task[1]
    return {"index": index, "error": f"{reason} while rendering sample {index}", "host": socket.gethostname()}


class _executor:
    """Context manager yielding `submit(list of arg tuples) -> iterator of records`.

    Each process that renders holds one RenderWorker. Locally those are spawned processes
    (pool.py), each with cores/K render threads, recycled after `job.samples_per_worker`
    samples so that memory stays flat in long runs, and watched: a worker that dies or stalls costs
    its sample one attempt, never a hang. A single worker with no more than that many samples
    renders in this process (no start-up cost). With Ray, each worker is a Ray actor.
    """

    def __init__(self, job: RenderJob, family, variant: str, threads: int, count: int):
        self.job, self.family, self.variant, self.threads, self.count = job, family, variant, threads, count
        self.pool = self.in_process = None
        self.private = None  # the job's private temporary folder (the workers' template plan)
        self.started_ray = False
        # A short run sizes its template for as many scenes as it renders, at most.
        self.warmup = min(TEMPLATE_WARMUP_SCENES, count)

    def __enter__(self):
        if self.job.backend == "ray":
            return self._enter_ray()
        worker_args = (str(self.job.scene_file), self.variant, self.threads, self.warmup)
        if self.job.workers == 1 and self.count <= self.job.samples_per_worker:
            self.in_process = RenderWorker(*worker_args)
            return lambda tasks: (self.in_process.render_safely(*task) for task in tasks)
        # Sized once here, not in every worker (each would build the same warm-up scenes).
        self.private = tempfile.mkdtemp(prefix="synthglass-job-")
        worker_args = (*worker_args, write_plan(self._plan(), Path(self.private)))

        self.pool = WorkerPool(
            workers=self.job.workers,
            function=RenderWorker.render_safely,
            on_lost=_lost_worker_record,
            make_worker=RenderWorker,
            worker_args=worker_args,
            tasks_per_worker=self.job.samples_per_worker,
            stall=StallRule(fixed_s=self.job.stall_timeout),
        )
        return self.pool.run

    def _enter_ray(self):
        """Samples handed to Ray actors, one RenderWorker each, as many as the cluster's CPUs
        hold at `threads` each (and no more than there are samples)."""
        ray = import_ray()
        from ray.util import ActorPool

        if not ray.is_initialized():
            if self.job.ray_address:
                ray.init(address=self.job.ray_address, log_to_driver=False)
            else:
                ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
            self.started_ray = True
        threads = self.job.threads or 1
        actors = max(1, min(self.count, int(ray.cluster_resources().get("CPU", 1) // threads)))
        worker = ray.remote(num_cpus=threads)(RenderWorker)
        # Paths as the actors see them: they need not share this process's working directory.
        scene_file = str(self.job.scene_file.resolve())
        plan = ray.put(self._plan())
        pool = ActorPool([worker.remote(scene_file, self.variant, threads, self.warmup, plan) for _ in range(actors)])

        def submit(tasks):
            resolved = [(str(Path(out).resolve()), *rest) for out, *rest in tasks]
            return pool.map_unordered(lambda actor, task: actor.render_safely.remote(*task), resolved)

        return submit

    def _plan(self):
        """The render template's plan for every worker of this job (worker.warmup_plan), made in
        this process, which has selected the job's variant."""
        return warmup_plan(self.family, self.job.settings, self.warmup)

    def __exit__(self, *exc_info):
        if self.in_process is not None:
            self.in_process.close()
        if self.pool is not None:
            self.pool.close()
        if self.private is not None:
            shutil.rmtree(self.private, ignore_errors=True)
        if self.started_ray:
            import_ray().shutdown()


def import_ray():
    try:
        import ray
    except ImportError:
        raise UserError("--backend ray needs Ray: pip install 'synthglass[ray]'") from None
    return ray
