"""The ground side's subcommands of ``lander-rt`` (found through entry points), and a run's
outputs: CSV, summaries, figures."""
