"""Transfer across N: a policy trained on one body rolled out on another, and the table
across N of a study's runs."""
