"""Faults injected into a run's camera on purpose (tests, benchmarks of robustness): a wrapper
around whatever camera the pipeline has, configured in the pipeline's `faults.camera` block and
drawn from the run's seed. See docs/faults.md.

config.py holds the pydantic models (imported by the pipeline model, so it imports nothing of
the runtime); camera.py the wrapper; the other modules the faults it combines.
"""
