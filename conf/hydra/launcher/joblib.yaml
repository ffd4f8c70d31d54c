# @package hydra.launcher
# The joblib launcher (hydra-joblib-launcher) with at most 2 jobs at a time by default:
# each experiment is single-threaded (libsvm, numpy), and 2 is the cores of the reference
# machine. This file shadows the plugin's own `joblib` option (same keys, same target);
# override with hydra.launcher.n_jobs=N.
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 2
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
