"""FMI: FMU export (``export``: the modelDescription from the C tables, the zip) and the
import of a plant FMU through FMPy (``docs/fmi.md``).

May import: ``ehalab.sim``, ``ehalab.model`` and the package's utilities; nothing below
imports it except the command line.
"""
