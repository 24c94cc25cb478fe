"""Pipeline files: YAML with source positions, validated in two phases (skeleton, then each
stage's options against its plugin's Config)."""

from .load import load_pipeline, validate_pipeline
from .model import PipelineConfig

__all__ = ["PipelineConfig", "load_pipeline", "validate_pipeline"]
