from videoworld.cli import main

main()
