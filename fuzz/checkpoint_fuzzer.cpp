// libFuzzer target: the bytes as a checkpoint file (include/snake_rl/train/checkpoint.h, session.h). Loading
// anything must end in a snake_rl::Error, never a crash, an abort, a huge allocation or a hang.
//
// Input: bytes that start with the checkpoint magic are the whole file (container header, CRC, payload); any
// other bytes are a payload, wrapped in a valid container first (wrapContainer), so random bytes get past the
// CRC to the deserializers (spec, trainer, env states, agent: BinaryReader). The corpus holds both kinds: tiny runs
// of the package's `train` tool, their checkpoints whole (*.ckpt) and without the 42-byte header (*.payload).
// The file goes to a temp file (the API takes paths) and is loaded as `evaluate` loads it
// (loadTrainerForEvaluation: agent only), then with the training envs' states (a resume). A checkpoint that
// loaded is one to continue from, so the trainer then takes a few training steps.
#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>

#include "fuzz_util.h"
#include "snake_rl/common/file_io.h"
#include "snake_rl/train/checkpoint.h"
#include "snake_rl/train/session.h"

namespace
{
using namespace snake_rl;

// src/train/checkpoint.cpp's container constants.
const char* const kMagic = "SNAKECKP";
const char* const kKind = "checkpoint";

const std::string& tempPath()
{
  static const std::string kPath = []
  {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir && *dir ? dir : "/tmp") + "/snake_rl_checkpoint_fuzzer." + std::to_string(::getpid()) +
           ".ckpt";
  }();
  static const bool kRemovedAtExit = std::atexit([] { ::unlink(tempPath().c_str()); }) == 0;
  (void)kRemovedAtExit;
  return kPath;
}

void writeBytes(const std::string& path, const std::string& bytes)
{
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out)
    fuzz::violated("cannot write the temp file " + path);
}

void loadAndContinue(const std::string& path)
{
  std::string payload;
  const train::RunSpec spec = train::readCheckpointSpec(path, &payload);
  // What loadTrainerForEvaluation will build: only built-in envs (a fuzzed URDF path would read any file) and
  // agents within the fuzzers' budget (fuzz_util.h).
  const train::RunConfig config = train::parseRunConfig(train::parseYaml(spec.config_yaml, path), path);
  if (!fuzz::isBuiltinEnv(config.env) || !fuzz::agentFitsBudget(config, 64, 16))
    return;
  const std::unique_ptr<train::Trainer> trainer = train::loadTrainerForEvaluation(path, "", 1000003, nullptr, 1);
  train::loadCheckpointInto(payload, path, *trainer, false);
  train::TrainerConfig& tc = trainer->mutableConfig();
  tc.total_steps = trainer->state().step + 3;
  tc.total_episodes = 0;
  tc.eval_every = 0;
  tc.checkpoint_every = 0;
  for (int k = 0; k < 3 && trainer->step(); ++k)
  {
  }
}
}  // namespace

// libFuzzer's entry point, named by libFuzzer.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)  // NOLINT(readability-identifier-naming)
{
  std::string bytes = fuzz::bytesOf(data, size);
  if (bytes.compare(0, 8, kMagic) != 0)
    bytes = wrapContainer(kMagic, train::kCheckpointVersion, kKind, bytes);
  writeBytes(tempPath(), bytes);
  try
  {
    loadAndContinue(tempPath());
  }
  catch (const Error&)
  {
  }
  return 0;
}
