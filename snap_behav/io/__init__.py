"""Reading and writing the project's tables and output files safely."""
