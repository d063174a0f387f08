"""Speed and parity measurements of mrbench (not part of the installed package).

``bench`` is ``make bench``; ``flops``, ``reference_loop``, ``workers``, ``projection``,
``original_timing`` and ``summary`` are its parts; ``parity`` compares the authors' models with
mrbench's on the same folds. Run from the repository root (``python -m benchmarks.bench``).
"""
