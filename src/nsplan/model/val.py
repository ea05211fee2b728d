"""The VAL adapter's former home: a re-export of ``nsplan.external.val``.

VAL is an external tool, not model code, so the adapter now lives in ``nsplan.external``.
This module stays only because code written against the old path imports it (the
pipeline's aggregate stage, the command line's lazy import); new code imports
``nsplan.external.val``. Remove it once nothing imports it.
"""

from nsplan.external.val import ValVerdict, find_val, read_verdict, run_val

__all__ = ["ValVerdict", "find_val", "read_verdict", "run_val"]
