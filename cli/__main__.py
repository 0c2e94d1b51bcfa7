"""``python -m dep_arm_cli``: the same application as the ``dep-arm`` command."""

from dep_arm_cli import main

main()
