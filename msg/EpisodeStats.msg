# One per finished episode, on the policy node's ~episode. The return field is `episode_return`, not
# `return`: gencpp would emit a member named after the C++ keyword and no C++ node could include it.
uint64 episode
uint64 step                # total env steps when the episode ended
float64 episode_return
uint32 length
