"""Export: controllers as C99, the plant as an FMI co-simulation FMU."""
