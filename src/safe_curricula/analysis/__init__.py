"""Analysis of run directories: metrics from the logs, aggregates over seeds, plots and the report.

Needs the ``analysis`` extra (pandas, matplotlib, rliable): ``pip install 'safe-curricula[analysis]'``.
"""
