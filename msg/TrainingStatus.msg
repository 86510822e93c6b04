# The policy node's state, published on ~status (1 Hz) and answered by ~get_status.
string run_id
string state               # idle, training, paused, evaluating, waiting_for_sim, done, deploying, error
string algorithm
uint64 step
uint64 total_steps
uint64 episode
float64 last_return
float64 mean_return_100    # mean return of the last 100 episodes
float64 steps_per_second
float64 elapsed            # s of wall time in the run
string[] loss_names
float64[] loss_values
