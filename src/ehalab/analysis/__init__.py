"""The analysis layer: metrics, summaries, linearisation, margins, accuracy,
the energy ledger (issue 18 moves the flat modules here)."""
