"""Reliability harness: structure-aware fuzzing of scenarios, policies and FMUs."""
