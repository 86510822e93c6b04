// Typed exceptions of the core. Each says what was wrong and where (file, element, key, index); the ROS
// nodes and CLIs catch them at the boundary and turn them into `success: false` or a non-zero exit.
#pragma once

#include <stdexcept>
#include <string>

namespace snake_rl
{
/// Base of every exception the core throws on purpose.
class Error : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/// A matrix or vector of the wrong size was handed to a component ("Dense::forward: input has 3 rows, expected 4").
class ShapeError : public Error
{
public:
  using Error::Error;
};

/// A value outside its domain: NaN or Inf actions, negative counts, unknown names.
class InvalidArgument : public Error
{
public:
  using Error::Error;
};

/// A robot or simulation model that cannot be read or compiled (URDF, MJCF, MuJoCo errors).
class ModelError : public Error
{
public:
  using Error::Error;
};

/// A configuration (YAML) error: unknown key, wrong type, value out of range. Names the key.
class ConfigError : public Error
{
public:
  using Error::Error;
};

/// A serialized file or buffer that is missing, truncated, corrupt or of the wrong kind or version.
class SerializationError : public Error
{
public:
  using Error::Error;
};

/// Reading or writing a file failed at the operating-system level.
class IoError : public Error
{
public:
  using Error::Error;
};

/// An env whose backend is gone for now (a ROS simulator that died and has not come back yet). Thrown by
/// Env::reset or Env::step; the trainer drops the episode in flight and tries again later.
class EnvUnavailable : public Error
{
public:
  using Error::Error;
};

/// The ROS env's simulator cannot be reached: none answered within the timeout, the owner stopped the wait for a
/// lost one (RosSwimmerEnvOptions::should_abort), or it refuses to step (paused). Names the sim and what was waited
/// for. An EnvUnavailable, so the trainer handles it like any backend that is gone for now.
class SimUnavailable : public EnvUnavailable
{
public:
  using EnvUnavailable::EnvUnavailable;
};

}  // namespace snake_rl
