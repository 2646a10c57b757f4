from rubdyn.cli.app import main

main()
