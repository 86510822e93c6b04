// Fault injection: the `train` tool is killed with SIGKILL 20 times at random moments (some of them inside a
// checkpoint write). After every kill each checkpoint file the run left loads, and the run resumes from the
// newest one; the chain of resumed runs gives exactly the episodes of a run that was never killed, and a run
// directory opened again removes the temporary files the killed writes left behind. SIGINT and SIGTERM stop the
// tool with interrupted.ckpt, from which the run resumes to the same episodes.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "snake_rl/common/file_io.h"
#include "snake_rl/train/checkpoint.h"
#include "snake_rl/train/run_directory.h"
#include "snake_rl/train/session.h"

namespace fs = std::filesystem;

namespace
{
constexpr int kKills = 20;
constexpr uint64_t kSteps = 6000;
const std::string kLongEvaluation = "trainer.eval_episodes=20000";  // 4M Pendulum steps, many seconds

// DDPG on Pendulum, small, with a checkpoint (replay buffer included: a few hundred KB, each write fsync'ed)
// every 300 steps, so that a random moment often falls inside a write.
const std::vector<std::string> kOverrides = {"agent.actor_hidden=[32, 32]", "agent.critic_hidden=[32, 32]",
                                             "agent.learning_starts=300",   "agent.random_steps=300",
                                             "agent.buffer_size=10000",     "trainer.checkpoint_every=300",
                                             "trainer.keep_checkpoints=2",  "trainer.eval_every=0",
                                             "trainer.eval_episodes=2",     "trainer.threads=1"};

std::string tempDir(const std::string& name)
{
  const fs::path p = fs::path(::testing::TempDir()) / ("snake_rl_faults_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

std::vector<std::string> trainArgs(const std::string& out, const std::string& resume)
{
  std::vector<std::string> args = {SNAKE_RL_TRAIN_BIN, "--steps", std::to_string(kSteps), "--out", out, "--quiet"};
  if (resume.empty())
  {
    for (const char* a : {"--algorithm", "ddpg", "--env", "pendulum", "--seed", "5"})
      args.emplace_back(a);
  }
  else
  {
    args.emplace_back("--resume");
    args.push_back(resume);
  }
  for (const std::string& o : kOverrides)
  {
    args.emplace_back("--set");
    args.push_back(o);
  }
  return args;
}

/// Starts `args` with stdout and stderr to `log`; returns the child's pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& log)
{
  const pid_t pid = ::fork();
  if (pid == 0)
  {
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (const std::string& a : args)
      argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::FILE* f = std::freopen(log.c_str(), "w", stdout);
    if (f != nullptr)
      ::dup2(::fileno(stdout), STDERR_FILENO);
    ::setenv("SNAKE_RL_DIR", SNAKE_RL_SOURCE_DIR, 1);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

/// The episodes.csv rows without the wall_s column.
std::vector<std::string> episodeRows(const std::string& dir)
{
  std::ifstream in(dir + "/episodes.csv");
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line))
    rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

uint64_t stepOfRow(const std::string& row)
{
  std::stringstream ss(row);
  std::string episode;
  std::string step;
  std::getline(ss, episode, ',');
  std::getline(ss, step, ',');
  return std::stoull(step);
}

/// step_<N>.ckpt files of `dir`'s run, by N.
std::vector<std::pair<uint64_t, std::string>> periodicCheckpoints(const std::string& dir)
{
  std::vector<std::pair<uint64_t, std::string>> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "checkpoints", ec))
  {
    const std::string name = e.path().filename().string();
    if (name.rfind("step_", 0) == 0 && name.size() > 10 && name.compare(name.size() - 5, 5, ".ckpt") == 0)
      found.emplace_back(std::stoull(name.substr(5, name.size() - 10)), e.path().string());
  }
  std::sort(found.begin(), found.end());
  return found;
}

int countTemporaries(const std::string& dir)
{
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    n += e.path().filename().string().find(".tmp.") != std::string::npos ? 1 : 0;
  return n;
}
}  // namespace

TEST(FaultInjection, ARunKilledTwentyTimesResumesFromItsNewestCheckpointToTheSameEpisodes)
{
  ASSERT_TRUE(fs::exists(SNAKE_RL_TRAIN_BIN)) << SNAKE_RL_TRAIN_BIN;
  // The run as it goes without a fault, and how long it takes here.
  const std::string reference = tempDir("reference");
  const auto t0 = std::chrono::steady_clock::now();
  {
    const pid_t pid = spawn(trainArgs(reference, ""), reference + ".log");
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "see " << reference << ".log";
  }
  const double run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::vector<std::string> expected = episodeRows(reference);
  ASSERT_EQ(stepOfRow(expected.back()), kSteps);

  std::mt19937_64 rng(2026);
  // Each attempt lives up to a third of a whole run, so that kills land at every stage, and a chain of 20
  // attempts gets through the run.
  std::uniform_real_distribution<double> lifetime(0.05, std::max(0.2, run_seconds / 3.0));
  std::string resume;
  uint64_t resumed_at = 0;
  int kills = 0;
  int cut_writes = 0;
  int attempt = 0;
  for (; kills < kKills; ++attempt)
  {
    ASSERT_LT(attempt, 4 * kKills) << "the run finished before every kill; it is too short for this machine";
    const std::string out = tempDir("attempt" + std::to_string(attempt));
    const pid_t pid = spawn(trainArgs(out, resume), out + ".log");
    std::this_thread::sleep_for(std::chrono::duration<double>(lifetime(rng)));
    const bool killed = ::kill(pid, SIGKILL) == 0;
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    if (WIFEXITED(status))
    {
      // It finished before the kill: start the chain over so that every kill still lands mid-run.
      ASSERT_EQ(WEXITSTATUS(status), 0) << "see " << out << ".log";
      resume.clear();
      resumed_at = 0;
      continue;
    }
    ASSERT_TRUE(killed && WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    ++kills;

    // Whatever the moment, every checkpoint file there loads in full, agent and replay buffer included (a write
    // cut short never has the final name).
    for (const auto& [step, path] : periodicCheckpoints(out))
    {
      EXPECT_NO_THROW(snake_rl::train::loadTrainerForEvaluation(path, "", 0)) << path << " (attempt " << attempt << ")";
    }
    // The episodes it logged before it died are the reference's.
    const std::vector<std::string> rows = episodeRows(out);
    for (const std::string& row : rows)
    {
      const uint64_t step = stepOfRow(row);
      if (step <= resumed_at)
        continue;
      const auto it =
          std::find_if(expected.begin(), expected.end(), [step](const std::string& r) { return stepOfRow(r) == step; });
      ASSERT_NE(it, expected.end()) << row;
      EXPECT_EQ(row, *it) << "attempt " << attempt;
    }
    // A run directory opened again (train --force) removes what the killed writes left.
    const int left = countTemporaries(out + "/checkpoints");
    cut_writes += left > 0 ? 1 : 0;
    if (left > 0)
    {
      EXPECT_EQ(snake_rl::removeStaleTemporaryFiles(out + "/checkpoints"), left);
      EXPECT_EQ(countTemporaries(out + "/checkpoints"), 0);
    }
    const auto checkpoints = periodicCheckpoints(out);
    if (!checkpoints.empty() && checkpoints.back().first > resumed_at)
    {
      resume = checkpoints.back().second;
      resumed_at = checkpoints.back().first;
    }
  }

  // The last resume, left alone, ends the run: its episodes are the reference's, and so is its final score.
  const std::string last = tempDir("last");
  const pid_t pid = spawn(trainArgs(last, resume), last + ".log");
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "see " << last << ".log";
  std::vector<std::string> tail;
  for (const std::string& row : expected)
    if (stepOfRow(row) > resumed_at)
      tail.push_back(row);
  EXPECT_EQ(episodeRows(last), tail);
  std::ifstream a(reference + "/evaluations.csv");
  std::ifstream b(last + "/evaluations.csv");
  std::string la;
  std::string lb;
  while (std::getline(a, la))
  {
    ASSERT_TRUE(std::getline(b, lb));
    EXPECT_EQ(la.substr(0, la.rfind(',')), lb.substr(0, lb.rfind(',')));  // all but wall_s
  }
  std::cout << "[ fault    ] " << kills << " kills in " << attempt << " attempts, " << cut_writes
            << " of them inside a checkpoint write; resumed from step " << resumed_at << " of " << kSteps
            << " at the end; one run takes " << run_seconds << " s\n";
  EXPECT_GT(resumed_at, 0u);
  for (int k = 0; k < attempt; ++k)
    fs::remove_all(tempDir("attempt" + std::to_string(k)));
  fs::remove_all(reference);
  fs::remove_all(last);
}

TEST(FaultInjection, SigintAndSigtermSaveTheRunWhichThenResumesToTheSameEpisodes)
{
  const std::string reference = tempDir("sig_reference");
  {
    const pid_t pid = spawn(trainArgs(reference, ""), reference + ".log");
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "see " << reference << ".log";
  }
  const std::vector<std::string> expected = episodeRows(reference);
  for (const int sig : {SIGINT, SIGTERM})
  {
    SCOPED_TRACE(sig == SIGINT ? "SIGINT" : "SIGTERM");
    const std::string out = tempDir(std::string("sig") + std::to_string(sig));
    const pid_t pid = spawn(trainArgs(out, ""), out + ".log");
    // Late enough that it is training (the first episodes are logged), early enough that it is not done.
    for (int k = 0; k < 400 && episodeRows(out).size() < 2; ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_EQ(::kill(pid, sig), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status)) << "see " << out << ".log";
    EXPECT_EQ(WEXITSTATUS(status), 130);  // 128 + SIGINT, as a shell reports an interrupted command
    const std::string saved = out + "/checkpoints/interrupted.ckpt";
    ASSERT_TRUE(fs::exists(saved)) << "see " << out << ".log";
    const uint64_t at = snake_rl::train::loadTrainerForEvaluation(saved, "", 0)->state().step;
    EXPECT_GT(at, 0u);
    EXPECT_LT(at, kSteps);
    std::ifstream log(out + ".log");
    const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("resume with --resume " + saved), std::string::npos) << text;

    const std::string resumed = out + "_resumed";
    fs::remove_all(resumed);
    const pid_t again = spawn(trainArgs(resumed, saved), resumed + ".log");
    ASSERT_EQ(::waitpid(again, &status, 0), again);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "see " << resumed << ".log";
    std::vector<std::string> tail;
    for (const std::string& row : expected)
      if (stepOfRow(row) > at)
        tail.push_back(row);
    EXPECT_EQ(episodeRows(resumed), tail);
    fs::remove_all(out);
    fs::remove_all(resumed);
  }
  fs::remove_all(reference);
}

TEST(FaultInjection, ASignalEndsALongEvaluationAtOnceAndSavesTheRunAtItsStep)
{
  // An evaluation of 20,000 Pendulum episodes (4M steps, many seconds): a periodic one at step 3000, or the
  // final one. Without should_stop a signal would wait for it.
  for (const uint64_t at : {uint64_t{3000}, kSteps})
  {
    SCOPED_TRACE("evaluation at step " + std::to_string(at));
    const std::string out = tempDir("evalsig" + std::to_string(at));
    std::vector<std::string> args = trainArgs(out, "");
    const std::string every = "trainer.eval_every=" + std::string(at == kSteps ? "0" : "3000");
    for (const std::string* o : {&every, &kLongEvaluation})
    {
      args.emplace_back("--set");
      args.push_back(*o);
    }
    const pid_t pid = spawn(args, out + ".log");
    // The episode that ends at `at` is logged before the evaluation starts.
    bool reached = false;
    for (int k = 0; k < 6000 && !reached; ++k)
    {
      const std::vector<std::string> rows = episodeRows(out);
      reached = !rows.empty() && stepOfRow(rows.back()) >= at;
      if (!reached)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_TRUE(reached);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // well inside the evaluation
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(::kill(pid, SIGINT), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(WIFEXITED(status)) << "see " << out << ".log";
    EXPECT_EQ(WEXITSTATUS(status), 130);
    EXPECT_LT(took, 2.0);  // the whole evaluation would take many seconds
    const std::string saved = out + "/checkpoints/interrupted.ckpt";
    ASSERT_TRUE(fs::exists(saved));
    EXPECT_EQ(snake_rl::train::loadTrainerForEvaluation(saved, "", 0)->state().step, at);
    EXPECT_FALSE(fs::exists(out + "/checkpoints/final.ckpt"));
    // The interrupted evaluation is not logged.
    std::ifstream evals(out + "/evaluations.csv");
    std::string line;
    int rows = 0;
    while (std::getline(evals, line))
      ++rows;
    EXPECT_EQ(rows, 1) << "a header only; see " << out;
    if (!HasFailure())
      fs::remove_all(out);
  }
}

TEST(FaultInjection, OpeningARunDirectoryRemovesTheTemporaryFilesOfDeadWritersOnly)
{
  const std::string out = tempDir("stale");
  fs::create_directories(out + "/checkpoints");
  // A pid that is certainly dead: a child that has exited and been reaped.
  const pid_t dead = ::fork();
  if (dead == 0)
    ::_exit(0);
  int status = 0;
  ASSERT_EQ(::waitpid(dead, &status, 0), dead);
  const std::string stale = out + "/checkpoints/step_300.ckpt.tmp." + std::to_string(dead) + ".12345";
  const std::string live = out + "/checkpoints/step_600.ckpt.tmp." + std::to_string(::getpid()) + ".777";
  const std::string other = out + "/checkpoints/notes.tmp.txt";
  for (const std::string& path : {stale, live, other})
    std::ofstream(path) << "x";
  snake_rl::train::RunDirectory dir(out, true);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));   // a write in progress in a live process
  EXPECT_TRUE(fs::exists(other));  // not one of ours
  fs::remove_all(out);
}
