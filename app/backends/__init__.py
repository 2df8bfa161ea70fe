"""Robot backends: the interface every motion goes through, the safety-gated wrapper, the fake."""
