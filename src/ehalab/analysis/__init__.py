"""Analysis of runs and data: identification (:mod:`ehalab.analysis.fit`)."""
