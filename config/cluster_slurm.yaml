# Dask on a SLURM cluster (pi2aan-study / pi2aan-compare / pi2aan-sweep --cluster slurm
# --cluster-config config/cluster_slurm.yaml). Every key but 'jobs' is a keyword of
# dask_jobqueue.SLURMCluster (https://jobqueue.dask.org/en/latest/generated/dask_jobqueue.SLURMCluster.html);
# adapt queue/account/walltime to your cluster. One subject is single-threaded Python: one worker
# process per core, one thread each.
jobs: 4                    # SLURM jobs to start (each runs 'processes' workers)
queue: normal              # partition
# account: my_lab
cores: 8                   # cores per job
processes: 8               # worker processes per job (one subject at a time each)
memory: 16GB               # per job (a paper-protocol subject needs < 0.5 GB)
walltime: "02:00:00"
job_extra_directives: []
# the job must start workers from the same environment as the client:
# job_script_prologue: ["source /path/to/pi2aan/.venv/bin/activate"]
worker_extra_args: ["--nthreads", "1"]
# local_directory: /scratch/$USER/dask   # worker spill space; --out must be on a shared filesystem
