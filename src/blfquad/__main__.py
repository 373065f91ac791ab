from blfquad.cli import main

main()
