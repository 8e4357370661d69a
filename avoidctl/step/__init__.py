"""The step: the pure per-frame computation, clamp -> n_t -> s_t -> phase -> motion target ->
envelope. No I/O, no clock, no randomness, and nothing imported from the layers above it."""
