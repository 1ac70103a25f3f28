"""Executes a plan on a rig: the command streamer, step execution, safety on every exit path."""

from benchrig.runner.run import LOG_NAME, RunOptions, RunResult, run_plan

__all__ = ["LOG_NAME", "RunOptions", "RunResult", "run_plan"]
