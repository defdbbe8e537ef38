# The rig firmware for an Arduino Uno, built with Debian's arduino-mk (firmware/README.md).
#   make              ->  build-uno/frictionlab_rig_.hex (and .elf)
#   make upload       ->  flash it (MONITOR_PORT = /dev/ttyACM0 by default)
BOARD_TAG = uno
TARGET = frictionlab_rig
ARDUINO_DIR ?= /usr/share/arduino
ARDMK_DIR ?= /usr/share/arduino
MONITOR_PORT ?= /dev/ttyACM0
# bookworm's Arduino core with avr-gcc 5.4 needs these two (WString.cpp)
CXXFLAGS_STD = -std=gnu++11
CPPFLAGS += -DDECIMAL_DIG=17
CFLAGS_STD = -std=gnu99
CPPFLAGS += -I../core
include $(ARDMK_DIR)/Arduino.mk
