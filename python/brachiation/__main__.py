from brachiation.cli import main

main()
