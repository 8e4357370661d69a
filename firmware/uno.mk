# Builds the sketch in the current folder for an Arduino UNO with Debian's Arduino
# toolchain (apt-get install arduino-mk arduino-core-avr gcc-avr avr-libc).
# firmware/build.sh runs it in each sketch's folder; by hand:
#   make -C firmware/hcsr04 -f ../uno.mk OBJDIR=/tmp/build-hcsr04
# SKETCH_DEFINES adds -D flags (build.sh's -D), e.g. SKETCH_DEFINES=-DSENSOR_COUNT=1.
BOARD_TAG = uno
ARDUINO_DIR = /usr/share/arduino
ARDMK_DIR = /usr/share/arduino
# Debian's core: WString.cpp uses DECIMAL_DIG, which avr-libc does not define.
CPPFLAGS += -DDECIMAL_DIG=17 $(SKETCH_DEFINES)
include $(ARDMK_DIR)/Arduino.mk
