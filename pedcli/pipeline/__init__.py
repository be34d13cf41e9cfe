"""Reproducible pipelines: a YAML file of pedcli stages, run with doit (``pedcli run``)."""

from pedcli.pipeline.spec import Pipeline, Stage, load_pipeline, parse_pipeline

__all__ = ["Pipeline", "Stage", "load_pipeline", "parse_pipeline"]
