from graspctl.cli import main

main()
