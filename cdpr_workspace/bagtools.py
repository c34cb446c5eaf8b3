"""Bag tools (rosbags): registered as sub-commands of `cdpr-workspace`."""

from __future__ import annotations


def add_commands(sub) -> None:
    """Register the bag sub-commands (none yet in this revision)."""


def run(args):
    raise SystemExit(f"unknown command {args.command}")
