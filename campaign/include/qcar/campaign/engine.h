#pragma once
// Engines of `qcar campaign run` (docs/campaign.md):
//   local  a pool of worker processes on this machine (`qcar campaign worker`),
//          each running a batch of jobs in-process, so that short jobs are
//          not dominated by process start-up; a failed job is retried
//          alone, up to --retries times, then recorded as failed.
//   slurm  one `sbatch --array` submission per round: each array task runs
//          `qcar campaign worker` over its share of the round's jobs, the
//          results land in the (shared) output folder; jobs without a result
//          after a round go to the next round, up to --retries.
// Both skip jobs that already have a result file (resume).
#include <stdexcept>
#include <string>
#include <vector>

#include "qcar/campaign/campaign.h"

namespace qcar::campaign {

/// SIGINT/SIGTERM stopped the run (exit 130); the results so far are kept.
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunOptions {
  std::string engine = "local";
  int jobs = 0;      ///< local workers; 0: the machine's cores
  int retries = 1;   ///< further attempts of a failed job
  int batch = 0;     ///< jobs per worker process (local); 0: automatic
  bool quiet = false;
  // slurm
  std::string partition, time, mem;
  int per_task = 0;  ///< jobs per array task; 0: 10 for in-process jobs (simulate, compare-laws), else 1
  bool wait = true;  ///< wait for the array (and further rounds); else submit one round and return
  std::string sbatch = "sbatch", squeue = "squeue";
};

struct RunSummary {
  std::size_t total = 0, skipped = 0, ran = 0, ok = 0, failed = 0;
  int workers = 0, batch = 0;
  double wall_s = 0;
  bool complete = false;  ///< every job has a result
  std::string slurm_job;  ///< the last array's job id
};

RunSummary run_local(const Campaign& c, const std::vector<Job>& jobs, const RunOptions& o);
RunSummary run_slurm(const Campaign& c, const std::vector<Job>& jobs, const RunOptions& o);

/// The worker: runs the named jobs one after the other in this process,
/// writing each result (a failure only at attempt >= max_attempts), and
/// says "start ID", "ok ID" or "fail ID STATUS" on stdout, one line each.
void run_worker(const Campaign& c, const std::vector<Job>& jobs, const std::vector<std::string>& ids, int attempt,
                int max_attempts, const std::string& engine);

/// Writes the failed result of a job that left none (its worker died).
void record_lost(const Campaign& c, const Job& j, int attempts, int status, const std::string& why,
                 const std::string& engine);

}  // namespace qcar::campaign
