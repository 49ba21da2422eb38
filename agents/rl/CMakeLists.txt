# The RL agent's learning logic: value iteration over the percept and
# tabular Q-learning. No gRPC, no I/O.
add_library(umwelt_rl STATIC agent.cc planner.cc q_learning.cc)
target_link_libraries(umwelt_rl
  PUBLIC umwelt_world absl::status absl::statusor absl::flat_hash_map
  PRIVATE absl::strings umwelt_warnings)
