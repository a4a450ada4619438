"""Benchmarks of the softarm core, each measured side by side with a plain numpy
reference in the same run (SPEC section 9), and the docs/BENCHMARKS.md report.

- ``numpy_reference``: the textbook numpy B, C, G, J of SPEC section 2.
- ``markdown_sections``: regenerates one marked section of a report file.
- ``report``: runs the Google Benchmark binary and the reference, writes the
  ``model`` section of docs/BENCHMARKS.md (``softarm bench``).
- ``lockstep``: the sim closed loop of the real processes through the harness
  against the plant offline in the same run, and where a tick's time goes
  (``process_load``); the ``lockstep`` section (``softarm bench --lockstep``).
- ``pinocchio_reference``: the ``pinocchio`` section, softarm against Pinocchio
  from C++ on the same RPPR chain (optional: skipped, saying so, without it).
"""
