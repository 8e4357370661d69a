"""``python -m avoidctl`` runs the same CLI as the ``avoidctl`` command."""

from avoidctl.cli import main

main()
