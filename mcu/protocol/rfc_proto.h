// SPDX-License-Identifier: MIT
// rfcam LED controller wire protocol: message ids, payload sizes, status codes (see docs/mcu-protocol.md).
#pragma once

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Bump RFC_PROTO_VERSION and RFC_PROTO_SPEC together whenever a layout changes; the hash of
// RFC_PROTO_SPEC is what identify compares, so a host and a firmware built from different
// headers refuse to talk instead of misreading each other's bytes.
#define RFC_PROTO_VERSION 2u

#define RFC_CHANNELS 24u       // 8 RGB LEDs x 3 sub-LEDs
#define RFC_PATTERN_SLOTS 2u   // slot 0 = H, slot 1 = H-bar
#define RFC_DUTY_MAX 4095u     // 12-bit duty: 4095 lights a channel for the whole flash window
#define RFC_MAX_PAYLOAD 64u

// Frame before COBS: len u8 | seq u8 | type u8 | payload[len] | crc16 (LE) over len..payload.
#define RFC_HDR_LEN 3u
#define RFC_CRC_LEN 2u
#define RFC_FRAME_MAX (RFC_HDR_LEN + RFC_MAX_PAYLOAD + RFC_CRC_LEN)
#define RFC_COBS_MAX (RFC_FRAME_MAX + RFC_FRAME_MAX / 254u + 1u)
// On the wire: 0x00 | COBS(frame) | 0x00. The leading zero flushes any garbage before it.
#define RFC_WIRE_MAX (RFC_COBS_MAX + 2u)

// Host -> MCU commands. Each is answered with the same seq by ACK or by its named reply.
enum rfc_cmd {
    RFC_CMD_IDENTIFY = 0x01,       // -> IDENTIFY_REPLY
    RFC_CMD_PING = 0x02,           // keepalive -> ACK
    RFC_CMD_SET_PATTERN = 0x03,    // u8 slot, u16 duty[24]
    RFC_CMD_SET_LIMITS = 0x04,     // u16 channel_duty_max, u32 total_duty_max
    RFC_CMD_SET_TIMING = 0x05,     // u32 frame_period_us, exposure_us, flash_delay_us, flash_window_us, pwm_period_us
    RFC_CMD_SET_MODE = 0x06,       // u8 trigger_mode, u8 select_mode, u8 slot
    RFC_CMD_SELECT_PATTERN = 0x07, // u8 slot
    RFC_CMD_GET_STATUS = 0x08,     // -> STATUS_REPLY
    RFC_CMD_SET_SAFETY = 0x09,     // u32 host_timeout_ms
    RFC_CMD_CLEAR_FAULT = 0x0A,
    RFC_CMD_STOP = 0x0B,
};

// MCU -> host replies (seq echoes the command) and events (seq is the MCU's event counter).
enum rfc_msg {
    RFC_MSG_ACK = 0x80,            // u8 status, u8 cmd, u16 detail
    RFC_MSG_IDENTIFY_REPLY = 0x81,
    RFC_MSG_STATUS_REPLY = 0x82,
    RFC_EVT_BOOT = 0xC0,           // u8 reset_cause, u32 proto_hash, u8 fw_major, fw_minor, fw_patch
    RFC_EVT_FLASH = 0xC1,
    RFC_EVT_FAULT = 0xC2,          // u8 fault, u8 leds_off, u64 at_ticks, u32 detail
    RFC_EVT_UNREPORTED = 0xC3,     // u32 first_frame_counter, u32 count, u64 first_start_ticks
};

#define RFC_ACK_LEN 4u
#define RFC_IDENTIFY_REPLY_LEN 31u
#define RFC_STATUS_REPLY_LEN 34u
#define RFC_BOOT_LEN 8u
#define RFC_FLASH_LEN 26u
#define RFC_FAULT_LEN 14u
#define RFC_UNREPORTED_LEN 16u
#define RFC_SET_PATTERN_LEN (1u + 2u * RFC_CHANNELS)
#define RFC_SET_LIMITS_LEN 6u
#define RFC_SET_TIMING_LEN 20u
#define RFC_SET_MODE_LEN 3u
#define RFC_SELECT_PATTERN_LEN 1u
#define RFC_SET_SAFETY_LEN 4u
#define RFC_BOARD_NAME_LEN 12u

enum rfc_status {
    RFC_OK = 0,
    RFC_E_LENGTH = 1,        // payload length wrong for the command
    RFC_E_RANGE = 2,         // a value outside its documented range; detail = field index
    RFC_E_CHANNEL_LIMIT = 3, // a duty above channel_duty_max; detail = channel
    RFC_E_TOTAL_LIMIT = 4,   // sum of duties above total_duty_max
    RFC_E_STATE = 5,         // not possible now (missing pattern/timing); detail says which
    RFC_E_FAULT = 6,         // a fault is latched: CLEAR_FAULT first
    RFC_E_UNKNOWN = 7,       // unknown command type
    RFC_E_BUSY = 8,          // refused while a trigger mode runs: STOP first
};

enum rfc_trigger_mode {
    RFC_TRIG_IDLE = 0,       // LEDs off, no trigger
    RFC_TRIG_MASTER = 1,     // MCU emits the sensor trigger every frame_period_us
    RFC_TRIG_FOLLOWER = 2,   // MCU flashes on the sensor's strobe/VSYNC edge
    RFC_TRIG_CONTINUOUS = 3, // continuous PWM at pwm_period_us (preview, calibration)
};

enum rfc_select_mode {
    RFC_SEL_ALTERNATE = 0,   // slot toggles every frame, starting with the SET_MODE slot
    RFC_SEL_GPIO = 1,        // pattern-select input sampled at each frame start
    RFC_SEL_COMMAND = 2,     // last SELECT_PATTERN (or the SET_MODE slot)
};

// FLASH event flags.
#define RFC_FLASH_LATE 0x01u     // the frame start or an edge ran later than the tolerance
#define RFC_FLASH_SKIPPED 0x02u  // no light in this frame (missed frame, pattern not valid)
#define RFC_FLASH_CLIPPED 0x04u  // the flash window was cut short (next strobe, stop, fault)
#define RFC_FLASH_FOLLOWER 0x08u // frame started by the strobe input, not by the MCU

enum rfc_fault {
    RFC_FAULT_NONE = 0,
    RFC_FAULT_HOST_SILENT = 1,     // no valid frame for longer than host_timeout_ms
    RFC_FAULT_PATTERN_INVALID = 2, // a running pattern no longer fits tightened limits
};

// reset_cause bits (from the chip's reset flags, 0 when unknown, e.g. under QEMU).
#define RFC_RESET_POWER 0x01u
#define RFC_RESET_PIN 0x02u
#define RFC_RESET_SOFTWARE 0x04u
#define RFC_RESET_WATCHDOG 0x08u
#define RFC_RESET_BROWNOUT 0x10u

// IDENTIFY_REPLY board_flags bits.
#define RFC_BOARD_EMULATED 0x01u  // clock tree not present (QEMU): timer rates are the model's
#define RFC_BOARD_HSE_FAIL 0x02u  // crystal did not start, running from the internal RC
#define RFC_BOARD_HOST_SIM 0x04u  // host HAL (tests, virtual rig)

// Every payload layout, in wire order. Its FNV-1a hash is the protocol hash.
#define RFC_PROTO_SPEC                                                                            \
    "rfcam-mcu/2;frame=len:u8,seq:u8,type:u8,payload,crc16ccitt:u16le;cobs;"                    \
    "01 IDENTIFY;81 IDENTIFY_REPLY=proto_version:u16,proto_hash:u32,fw:u8x3,board_flags:u8,"   \
    "tick_hz:u32,channels:u8,slots:u8,duty_max:u16,reset_cause:u8,board:c12;"                  \
    "02 PING;03 SET_PATTERN=slot:u8,duty:u16x24;"                                              \
    "04 SET_LIMITS=channel_duty_max:u16,total_duty_max:u32;"                                   \
    "05 SET_TIMING=frame_period_us:u32,exposure_us:u32,flash_delay_us:u32,flash_window_us:u32," \
    "pwm_period_us:u32;06 SET_MODE=trigger_mode:u8,select_mode:u8,slot:u8;"                    \
    "07 SELECT_PATTERN=slot:u8;08 GET_STATUS;"                                                 \
    "82 STATUS_REPLY=trigger_mode:u8,select_mode:u8,leds_on:u8,fault:u8,frame_counter:u32,"    \
    "now_ticks:u64,crc_errors:u16,frame_errors:u16,overflows:u16,unknown:u16,duplicates:u16,"  \
    "events_dropped:u16,patterns_valid:u8,reset_cause:u8,host_timeout_ms:u32;"                 \
    "09 SET_SAFETY=host_timeout_ms:u32;0A CLEAR_FAULT;0B STOP;"                                \
    "80 ACK=status:u8,cmd:u8,detail:u16;"                                                      \
    "C0 BOOT=reset_cause:u8,proto_hash:u32,fw:u8x3;"                                           \
    "C1 FLASH=frame_counter:u32,slot:u8,flags:u8,exposure_start_ticks:u64,"                    \
    "flash_offset_ticks:u32,flash_lit_ticks:u32,late_ticks:u32;"                               \
    "C2 FAULT=fault:u8,leds_off:u8,at_ticks:u64,detail:u32;"                                  \
    "C3 UNREPORTED=first_frame_counter:u32,count:u32,first_start_ticks:u64"

// FNV-1a (32-bit) of RFC_PROTO_SPEC.
uint32_t rfc_proto_hash(void);

// Little-endian field access; payloads are byte arrays, never packed structs.
static inline void rfc_put_u16(uint8_t* p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static inline void rfc_put_u32(uint8_t* p, uint32_t v) {
    rfc_put_u16(p, (uint16_t)v);
    rfc_put_u16(p + 2, (uint16_t)(v >> 16));
}
static inline void rfc_put_u64(uint8_t* p, uint64_t v) {
    rfc_put_u32(p, (uint32_t)v);
    rfc_put_u32(p + 4, (uint32_t)(v >> 32));
}
static inline uint16_t rfc_get_u16(const uint8_t* p) {
    return (uint16_t)(p[0] | (uint16_t)(p[1] << 8));
}
static inline uint32_t rfc_get_u32(const uint8_t* p) {
    return (uint32_t)rfc_get_u16(p) | ((uint32_t)rfc_get_u16(p + 2) << 16);
}
static inline uint64_t rfc_get_u64(const uint8_t* p) {
    return (uint64_t)rfc_get_u32(p) | ((uint64_t)rfc_get_u32(p + 4) << 32);
}

#ifdef __cplusplus
}
#endif
