"""What a vehicle knows of its predecessor: onboard sensing (the recorded path), V2V
messages by arc length, their ring-buffer histories and the imperfect channel.

May import: the foundation, ``latcosim.road`` and ``latcosim.vehicle``.
"""
