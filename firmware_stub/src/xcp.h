/**
 * @file xcp.h
 * @brief XCP slave on SxI (UART0): calibration and synchronous measurement of the
 *        running firmware by a calibration tool (the master).
 *
 * Transport (XCP on SxI): every packet in a frame of a 16-bit little-endian length,
 * a 16-bit counter and the packet, no checksum (pyxcp's default framing).
 * Protocol layer 1.0, Intel byte order, byte address granularity, no seed & key.
 * Commands: CONNECT, DISCONNECT, GET_STATUS, SYNCH, GET_COMM_MODE_INFO, SET_MTA,
 * UPLOAD, SHORT_UPLOAD, DOWNLOAD, and the dynamic DAQ set (FREE_DAQ, ALLOC_DAQ,
 * ALLOC_ODT, ALLOC_ODT_ENTRY, SET_DAQ_PTR, WRITE_DAQ, CLEAR_DAQ_LIST,
 * SET_DAQ_LIST_MODE, GET_DAQ_LIST_MODE, START_STOP_DAQ_LIST, START_STOP_SYNCH,
 * GET_DAQ_PROCESSOR_INFO, GET_DAQ_RESOLUTION_INFO, GET_DAQ_EVENT_INFO).
 * Memory access (UPLOAD, DOWNLOAD, DAQ entries) is limited to RAM; a DOWNLOAD is
 * written with interrupts masked, so a control step sees a parameter either before
 * or after the write, never half written.
 *
 * One event channel, 0: the control step. xcp_slave_event() (called by the control
 * interrupt after each step) samples every running DAQ list of the channel into a
 * queue of DTOs and clocks the receiver: a frame left incomplete for 20 events is
 * dropped (SxI frames have no start mark). xcp_slave_poll() (the main loop) answers
 * commands and sends the queued DTOs. A DTO that finds the queue full is counted as
 * lost.
 *
 * The numbers below are those the A2L's IF_DATA XCP states
 * (python/dynogen/a2l/xcp_slave.py).
 */
#ifndef FW_XCP_H
#define FW_XCP_H

#include <stdint.h>

/** Largest command / response packet (bytes). */
#define XCP_MAX_CTO (64u)
/** Largest DTO packet (bytes). */
#define XCP_MAX_DTO (64u)
/** DAQ lists, ODTs and ODT entries that can be allocated. */
#define XCP_MAX_DAQ (1u)
#define XCP_MAX_ODT (4u)
#define XCP_MAX_ODT_ENTRIES (16u)
/** Event channels: 0, the control step. */
#define XCP_MAX_EVENT_CHANNEL (1u)
#define XCP_EVENT_CONTROL_STEP (0u)
/** Largest ODT entry (bytes): a DTO holds the PID and the data. */
#define XCP_MAX_ODT_ENTRY_SIZE (XCP_MAX_DTO - 1u)
/** DTOs queued between the control interrupt and the main loop (a power of 2). */
#define XCP_DTO_QUEUE (32u)

/**
 * @brief Reset the slave (not connected, no DAQ lists).
 * @param[in] event_period_us cycle of the control-step event channel, microseconds
 */
void xcp_slave_init(uint32_t event_period_us);

/** Main loop: take a received byte, answer a complete command, send queued bytes. */
void xcp_slave_poll(void);

/**
 * @brief An event: sample the running DAQ lists of the channel (control interrupt).
 * @param[in] channel event channel number
 */
void xcp_slave_event(uint16_t channel);

/** @return DTOs lost since init because the queue was full */
uint32_t xcp_slave_lost_dtos(void);

#endif /* FW_XCP_H */
