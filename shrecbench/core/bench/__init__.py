"""The bench layer: data sets, generation, jobs, executors, the results store, the runner, reports.

Built on the plugin and geometry layers; plugins never import it.
"""
