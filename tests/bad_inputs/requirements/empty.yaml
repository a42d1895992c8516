# nothing is asked for
