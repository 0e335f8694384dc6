"""Subcommands of the dynogen CLI, one module each."""
