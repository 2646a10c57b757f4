from rubdyn.cli import main

main()
