// Wrapper chain access.
#include "snake_rl/env/wrapper.h"

namespace snake_rl::env
{
Wrapper::Wrapper(EnvPtr inner) : inner_(std::move(inner))
{
  if (!inner_)
    throw InvalidArgument("Wrapper: the inner env is null");
}

Env& Wrapper::unwrapped()
{
  Env* env = inner_.get();
  while (auto* w = dynamic_cast<Wrapper*>(env))
    env = w->inner_.get();
  return *env;
}

const Env& Wrapper::unwrapped() const
{
  return const_cast<Wrapper*>(this)->unwrapped();
}

}  // namespace snake_rl::env
