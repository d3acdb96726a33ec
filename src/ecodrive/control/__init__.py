"""The ego's controller: observations in, commands out. Nothing here imports a backend or SUMO."""
