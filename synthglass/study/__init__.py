"""The domain-gap study (`synthglass ablate`): a matrix of training runs evaluated on one test split.

- `study_config`: the typed study configuration (`configs/domain_gap*.yaml`);
- `sources`: the ways to train a cell (real_only, synthetic_only, pretrain_finetune, mixed), one
  class each;
- `cells`: the cells the matrix asks for, their training configs and stable ids;
- `data`: the renders, exports and proxy target a study caches and shares between cells;
- `run`: `StudyRunner`, which runs the missing cells and writes the outputs;
- `report`: results.csv, results.md and the plots.
"""
