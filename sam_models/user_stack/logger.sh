#!/bin/sh
# A stand-in logger: a shell loop that writes a heartbeat line every second.
while true; do
    echo "logger alive"
    sleep 1
done
