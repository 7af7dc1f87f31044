"""``python -m granex.cli``: the ``granex`` command."""

from granex.cli import main

__all__: list[str] = []


if __name__ == "__main__":  # pragma: no cover
    main()
