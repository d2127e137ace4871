"""The hardware supervisor process (``exo supervisor``) and the API's channel to it.

The process owns the robot: it wires the hardware layer's supervisor (``hardware.supervisor``:
lifecycle, loop, safety checks, the CAN buses) to the database (sessions, logs, audit) and
answers the API over one local channel (``channel``). One supervisor per robot.
"""
