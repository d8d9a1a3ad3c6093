from graspctl.entry import main

main()
