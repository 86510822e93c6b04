// Checkpoint file format.
#include "snake_rl/train/checkpoint.h"

#include "snake_rl/common/file_io.h"
#include "snake_rl/common/serialization.h"
#include "snake_rl/train/trainer.h"

namespace snake_rl::train
{
namespace
{
const char* const kMagic = "SNAKECKP";
const char* const kKind = "checkpoint";

void writeSpec(BinaryWriter& w, const RunSpec& spec)
{
  w.writeTag("spec");
  w.writeString(spec.algorithm);
  w.writeString(spec.env);
  w.write<uint64_t>(spec.seed);
  w.writeString(spec.config_yaml);
  w.write<int32_t>(spec.observation_dim);
  w.write<int32_t>(spec.action_dim);
}

RunSpec readSpec(BinaryReader& r)
{
  r.expectTag("spec");
  RunSpec spec;
  spec.algorithm = r.readString();
  spec.env = r.readString();
  spec.seed = r.read<uint64_t>();
  spec.config_yaml = r.readString();
  spec.observation_dim = r.read<int32_t>();
  spec.action_dim = r.read<int32_t>();
  return spec;
}
}  // namespace

void saveCheckpoint(const std::string& path, const RunSpec& spec, const Trainer& trainer, bool include_replay)
{
  BinaryWriter w;
  writeSpec(w, spec);
  trainer.save(w, include_replay);
  w.writeTag("end");
  writeFileAtomic(path, wrapContainer(kMagic, kCheckpointVersion, kKind, w.buffer()));
}

RunSpec readCheckpointSpec(const std::string& path, std::string* payload_out)
{
  std::string payload =
      unwrapContainer(readFile(path), kMagic, kOldestCheckpointVersion, kCheckpointVersion, kKind, path, nullptr);
  BinaryReader r(payload, path);
  RunSpec spec = readSpec(r);
  if (payload_out)
    *payload_out = std::move(payload);
  return spec;
}

void loadCheckpointInto(const std::string& payload, const std::string& path, Trainer& trainer, bool skip_env_states)
{
  BinaryReader r(payload, path);
  readSpec(r);
  trainer.load(r, skip_env_states);
  r.expectTag("end");
  if (!r.atEnd())
    r.fail("unexpected " + std::to_string(r.remaining()) + " bytes after the end of the checkpoint");
}

void loadCheckpointAgent(const std::string& payload, const std::string& path, rl::Agent& agent, env::Env& scratch_env)
{
  BinaryReader r(payload, path);
  readSpec(r);
  Trainer::loadAgentOnly(r, agent, scratch_env);
  r.expectTag("end");
  if (!r.atEnd())
    r.fail("unexpected " + std::to_string(r.remaining()) + " bytes after the end of the checkpoint");
}

}  // namespace snake_rl::train
