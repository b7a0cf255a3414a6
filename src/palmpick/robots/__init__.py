"""Robot backends behind one Protocol (base.py): sim/ (MuJoCo), lower/ (firmware over serial), dynamixel/."""
