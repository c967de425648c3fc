from tidemmps.cli import main

raise SystemExit(main())
