"""The model layer: units, circuit files, scenarios, result columns, the
binding to the core (issue 18 moves the flat modules here)."""
