"""Chunked runs over a grid of cells: a validated plan of cells (``_plan``), their draws
(``_sampling``), chunks (``_chunks``), checkpoints, shards, progress, TOML scan files, NetCDF
(``_io``); the one frame of every long run (``_chunked_run``) and its two kinds, the survival
scan (``_survival``: ``tp.scan``) and the members' critical amplitudes (``_thresholds``:
``tp.thresholds``)."""
