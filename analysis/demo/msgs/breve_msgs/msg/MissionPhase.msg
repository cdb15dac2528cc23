# The mission phase; published at a low rate and on every change.
builtin_interfaces/Time stamp
uint8 APPROACH=0
uint8 OPERATIONAL=1
uint8 RETREAT=2
uint8 phase
string name
