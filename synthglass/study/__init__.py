"""The domain-gap study (`synthglass ablate`): a matrix of training runs evaluated on one test split.

- `study_config`: the typed study configuration (`configs/domain_gap*.yaml`);
- `sources`: the ways to train a cell (real_only, synthetic_only, pretrain_finetune, mixed), one
  class each;
- `cells`: the cells the matrix asks for, their training configs and stable ids;
- `table_rows`: the rows of the study's tables as units (their names, `--row`, the row files
  that keep a row's results and that `--rows-from` reads back);
- `data`: the renders, exports and proxy target a study caches and shares between cells;
- `run`: `StudyRunner`, which renders the data the cells need (`prepare_data`, the one step that
  renders), runs the missing cells and writes the outputs;
- the outputs, each module one job: `outputs` (the step that reads the cells' folders and the
  row files and writes everything below), `rows` (a cell and seed as the outputs show it), `stored_paths` (paths
  relative to the study folder), `results_csv` (results.csv, results_by_group.csv), `aggregate`
  (groups of seeds, means, spreads and what they are over, knob contributions, hardest test
  groups), `results_md` (results.md's tables), `plots` (the PNG plots), `sheet` (the contact
  sheets of test predictions), `baselines` (what the trained cells must beat).
"""
