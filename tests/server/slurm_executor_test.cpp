// The Slurm executor's reading of Slurm's answers and its sbatch command line; the executor
// itself runs against a real cluster in tests/slurm/executor_test.sh.
#include "jobs/slurm_executor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace nscd::jobs {
namespace {

TEST(SlurmExecutor, ReadsScontrolsOneLinePerJob) {
  // Two jobs as `scontrol show job -o` prints them (shortened); a command with spaces.
  const std::string text =
      "JobId=12 JobName=granular-00ff UserId=root(0) GroupId=root(0) Priority=1 "
      "JobState=COMPLETED Reason=None Dependency=(null) ExitCode=0:0 DerivedExitCode=0:0 "
      "Command=exec 'granular' run params.json WorkDir=/d\n"
      "JobId=13 JobName=granular-11aa JobState=FAILED Reason=NonZeroExitCode ExitCode=3:0\n"
      "\n";
  const std::vector<SlurmJob> jobs = parse_scontrol_jobs(text);
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].id, "12");
  EXPECT_EQ(jobs[0].name, "granular-00ff");
  EXPECT_EQ(jobs[0].state, "COMPLETED");
  EXPECT_EQ(jobs[0].exit_code, "0:0");
  EXPECT_EQ(jobs[1].state, "FAILED");
  EXPECT_EQ(jobs[1].reason, "NonZeroExitCode");
  EXPECT_EQ(jobs[1].exit_code, "3:0");
  EXPECT_TRUE(parse_scontrol_jobs("No jobs in the system\n").empty());
}

TEST(SlurmExecutor, ReadsSbatchsJobId) {
  EXPECT_EQ(parse_sbatch_job_id("123\n").value_or(""), "123");
  EXPECT_EQ(parse_sbatch_job_id("123;cluster\n").value_or(""), "123");
  EXPECT_FALSE(parse_sbatch_job_id(""));
  EXPECT_FALSE(parse_sbatch_job_id("Submitted batch job 123\n"));
}

TEST(SlurmExecutor, MapsSlurmStatesOntoRuns) {
  EXPECT_EQ(slurm_phase("PENDING"), SlurmPhase::waiting);
  EXPECT_EQ(slurm_phase("RUNNING"), SlurmPhase::running);
  EXPECT_EQ(slurm_phase("COMPLETING"), SlurmPhase::running);
  EXPECT_EQ(slurm_phase("COMPLETED"), SlurmPhase::completed);
  for (const char* state : {"FAILED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "CANCELLED",
                            "CANCELLED by 0", "BOOT_FAIL", "DEADLINE", "PREEMPTED"}) {
    EXPECT_EQ(slurm_phase(state), SlurmPhase::ended_badly) << state;
  }
  EXPECT_TRUE(is_transient_slurm_error(
      "sbatch: error: Batch job submission failed: Unable to contact slurm controller (connect "
      "failure)"));
  EXPECT_FALSE(is_transient_slurm_error(
      "sbatch: error: Batch job submission failed: Invalid partition name specified"));
}

TEST(SlurmExecutor, QuotesForTheShell) {
  EXPECT_EQ(shell_quote("/data/run 1"), "'/data/run 1'");
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
}

TEST(SlurmExecutor, SubmitsGranularRunOnTheSharedFolder) {
  SlurmOptions options;
  options.partition = "batch";
  options.account = "granular";
  options.time_limit = "2:00:00";
  options.memory = "2G";
  options.cpus_per_run = 2;
  options.granular_program = "/opt/granular/bin/granular";
  options.data_dir = "/shared/data";
  const std::vector<std::string> argv = sbatch_command(options, "00ff00ff00ff00ff");
  auto has = [&argv](const std::string& arg) {
    return std::find(argv.begin(), argv.end(), arg) != argv.end();
  };
  EXPECT_EQ(argv.front(), "sbatch");
  EXPECT_TRUE(has("--parsable"));
  EXPECT_TRUE(has("--job-name=granular-00ff00ff00ff00ff"));
  EXPECT_TRUE(has("--partition=batch"));
  EXPECT_TRUE(has("--account=granular"));
  EXPECT_TRUE(has("--time=2:00:00"));
  EXPECT_TRUE(has("--mem=2G"));
  EXPECT_TRUE(has("--cpus-per-task=2"));
  EXPECT_TRUE(has("--chdir=/shared/data/slurm/00ff00ff00ff00ff"));
  EXPECT_TRUE(has("--requeue"));  // and a requeued job resumes from its checkpoint
  EXPECT_EQ(argv.back(),
            "--wrap=exec '/opt/granular/bin/granular' run "
            "'/shared/data/slurm/00ff00ff00ff00ff/params.json' --out "
            "'/shared/data/runs/00ff00ff00ff00ff.h5' --texture "
            "'/shared/data/slurm/00ff00ff00ff00ff/texture.json' --result "
            "'/shared/data/slurm/00ff00ff00ff00ff/result.json' --progress "
            "'/shared/data/slurm/00ff00ff00ff00ff/progress.json' --bed-cache '/shared/data/beds' "
            "--threads 2 --resume --checkpoint-every 60");
}

// A failed scancel is due again after 1, 2, 4 ... 60 s, then every 60 s, until forgotten.
TEST(SlurmExecutor, FailedCancelsAreRetriedWithBackoff) {
  using std::chrono::milliseconds;
  CancelRetries retries;
  const CancelRetries::Clock::time_point t0{};
  EXPECT_FALSE(retries.pending("17"));
  EXPECT_TRUE(retries.due(t0).empty());

  retries.failed("17", t0);
  EXPECT_TRUE(retries.pending("17"));
  EXPECT_EQ(retries.delay("17"), milliseconds(1000));
  EXPECT_TRUE(retries.due(t0 + milliseconds(999)).empty());
  EXPECT_EQ(retries.due(t0 + milliseconds(1000)), std::vector<std::string>{"17"});

  const std::vector<long> expected = {2000, 4000, 8000, 16000, 32000, 60000, 60000};
  auto now = t0 + milliseconds(1000);
  for (const long wait : expected) {
    retries.failed("17", now);
    EXPECT_EQ(retries.delay("17").count(), wait);
    EXPECT_TRUE(retries.due(now + milliseconds(wait - 1)).empty());
    now += milliseconds(wait);
    EXPECT_EQ(retries.due(now).size(), 1u);
  }
  retries.failed("17", now);  // next due 60 s on
  retries.failed("18", now);
  EXPECT_EQ(retries.due(now + milliseconds(1000)), (std::vector<std::string>{"18"}));
  retries.forget("17");
  EXPECT_FALSE(retries.pending("17"));
  EXPECT_EQ(retries.due(now + milliseconds(120000)), std::vector<std::string>{"18"});
}

}  // namespace
}  // namespace nscd::jobs
