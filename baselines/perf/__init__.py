"""Speed tooling: `speed` (env steps/s, AEC, cold start, install size: `auv-hunt bench-env`), `cold` (the
first-run workloads), `compile_profile` (where a first run's numba compile goes), `warmup` (`auv-hunt warmup`)."""
