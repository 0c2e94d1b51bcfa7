from dep_arm.cli import main

main()
