"""The render job: sample indices of a scene family -> native sample folders of one run.

- `run`: the run folder, shards, locks, resume, retries and the backends (in process, a local
  worker pool, Ray actors);
- `worker`: `RenderWorker`, what one rendering process holds, and one sample's stages
  (build -> render -> labels -> sensor -> write);
- `pool`: spawned worker processes that are recycled and watched, so a lost worker never hangs
  the job.
"""
