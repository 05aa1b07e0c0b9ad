"""Learning the RSU's policy: data (inD reader and recorder, transitions), offline CQL + BC,
online MAPPO. Learning code may import the env, the controllers and the simulation, never the
reverse; torch is imported only here and in the ``policy`` controller."""
