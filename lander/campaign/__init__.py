"""Landing campaigns: a spec of scenarios × seeds, run anywhere, stored, reported and compared.

``spec`` reads a campaign file into cells (each a mission `lander sim` could fly alone);
``runs`` flies one (cell, seed) and says how it went, whatever happens; ``store`` appends those
records to ``runs.jsonl`` so a killed campaign resumes; ``executors`` run them in local processes
or on a Ray cluster; ``runner`` ties those together with a progress line; ``stats``, ``report``
and ``compare`` read the results.
"""
