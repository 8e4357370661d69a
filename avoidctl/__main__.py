"""``python -m avoidctl`` runs the same CLI as the ``avoidctl`` command."""

from avoidctl.cli import main

if __name__ == "__main__":  # not when a spawned worker process imports this module
    main()
