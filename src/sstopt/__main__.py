"""``python -m sstopt``: the same as the ``sstopt`` command (:mod:`sstopt._entry`)."""

from ._entry import main

if __name__ == "__main__":
    raise SystemExit(main())
