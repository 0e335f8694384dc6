/**
 * @file xcp.c
 * @brief XCP slave on SxI (see xcp.h): SxI framing, command processor, dynamic DAQ.
 *
 * Contexts: the main loop runs xcp_slave_poll() (receive, commands, transmit); the
 * control interrupt runs xcp_slave_event() (DAQ sampling). They share the DAQ
 * configuration, which the main loop changes only while no list runs, and the DTO
 * queue: the interrupt writes slots and advances xcp_dto_head, the main loop sends
 * them and advances xcp_dto_tail (one writer per index).
 */
#include <stdbool.h>
#include <stdint.h>

#include "cpu.h"
#include "uart_cmsdk.h"
#include "xcp.h"

/* ---- protocol constants (ASAM MCD-1 XCP, protocol layer) ---- */
#define XCP_PID_RES (0xFFu)
#define XCP_PID_ERR (0xFEu)

#define XCP_CMD_CONNECT                 (0xFFu)
#define XCP_CMD_DISCONNECT              (0xFEu)
#define XCP_CMD_GET_STATUS              (0xFDu)
#define XCP_CMD_SYNCH                   (0xFCu)
#define XCP_CMD_GET_COMM_MODE_INFO      (0xFBu)
#define XCP_CMD_SET_MTA                 (0xF6u)
#define XCP_CMD_UPLOAD                  (0xF5u)
#define XCP_CMD_SHORT_UPLOAD            (0xF4u)
#define XCP_CMD_DOWNLOAD                (0xF0u)
#define XCP_CMD_CLEAR_DAQ_LIST          (0xE3u)
#define XCP_CMD_SET_DAQ_PTR             (0xE2u)
#define XCP_CMD_WRITE_DAQ               (0xE1u)
#define XCP_CMD_SET_DAQ_LIST_MODE       (0xE0u)
#define XCP_CMD_GET_DAQ_LIST_MODE       (0xDFu)
#define XCP_CMD_START_STOP_DAQ_LIST     (0xDEu)
#define XCP_CMD_START_STOP_SYNCH        (0xDDu)
#define XCP_CMD_GET_DAQ_PROCESSOR_INFO  (0xDAu)
#define XCP_CMD_GET_DAQ_RESOLUTION_INFO (0xD9u)
#define XCP_CMD_GET_DAQ_EVENT_INFO      (0xD7u)
#define XCP_CMD_FREE_DAQ                (0xD6u)
#define XCP_CMD_ALLOC_DAQ               (0xD5u)
#define XCP_CMD_ALLOC_ODT               (0xD4u)
#define XCP_CMD_ALLOC_ODT_ENTRY         (0xD3u)

#define XCP_ERR_CMD_SYNCH       (0x00u)
#define XCP_ERR_CMD_UNKNOWN     (0x20u)
#define XCP_ERR_CMD_SYNTAX      (0x21u)
#define XCP_ERR_OUT_OF_RANGE    (0x22u)
#define XCP_ERR_ACCESS_DENIED   (0x24u)
#define XCP_ERR_MODE_NOT_VALID  (0x27u)
#define XCP_ERR_SEQUENCE        (0x29u)
#define XCP_ERR_DAQ_CONFIG      (0x2Au)
#define XCP_ERR_MEMORY_OVERFLOW (0x30u)

/** CONNECT: RESOURCE (CAL/PAG, DAQ), COMM_MODE_BASIC (Intel, byte granularity,
 *  GET_COMM_MODE_INFO available), versions of the protocol and transport layers. */
#define XCP_RESOURCE_CAL_PAG     (0x01u)
#define XCP_RESOURCE_DAQ         (0x04u)
#define XCP_COMM_MODE_OPTIONAL   (0x80u)
#define XCP_PROTOCOL_VERSION     (0x01u)
#define XCP_TRANSPORT_VERSION    (0x01u)
#define XCP_DRIVER_VERSION       (0x10u)
/** GET_STATUS: session status bit of running DAQ. */
#define XCP_SESSION_DAQ_RUNNING  (0x40u)
/** GET_DAQ_PROCESSOR_INFO: dynamic configuration, prescaler; key byte 0 (absolute ODT
 *  numbers, free address extension, default optimisation). */
#define XCP_DAQ_PROPERTY_DYNAMIC   (0x01u)
#define XCP_DAQ_PROPERTY_PRESCALER (0x02u)
/** GET_DAQ_EVENT_INFO: the channel serves DAQ. */
#define XCP_EVENT_PROPERTY_DAQ   (0x04u)
/** DAQ list modes: the only bits a list may have here (none: no timestamp, no STIM,
 *  no PID_OFF); GET_DAQ_LIST_MODE's current-mode bits. */
#define XCP_DAQ_MODE_SELECTED    (0x01u)
#define XCP_DAQ_MODE_RUNNING     (0x40u)

/* ---- SxI framing: 16-bit length, 16-bit counter, no checksum ---- */
#define XCP_SXI_HEADER (4u)
/** A frame whose next byte is this many events (control steps) late is dropped: the
 *  framing has no start mark, so a lost byte would shift every later frame. */
#define XCP_RX_TIMEOUT_EVENTS (20u)
/** Transmit buffer (whole frames, main loop only; a power of 2). */
#define XCP_TX_BUFFER (1024u)

/* ---- memory the master may access: the RAM of the MPS2 boards ---- */
#define XCP_RAM_BASE (0x20000000u)
#define XCP_RAM_SIZE (0x00400000u)

/** The RAM as a byte array, placed at XCP_RAM_BASE by the XCP build's link
 *  (--defsym, firmware_stub/Makefile): memory access without integer-to-pointer casts. */
extern volatile uint8_t xcp_mem_ram[XCP_RAM_SIZE];

/** One ODT entry: RAM address and size in bytes. */
typedef struct
{
    uint32_t address;
    uint32_t size;
} xcp_odt_entry_t;

/** One ODT: its entries, a range of xcp_entries. */
typedef struct
{
    uint32_t first_entry;
    uint32_t n_entries;
} xcp_odt_t;

/** One DAQ list: its ODTs, a range of xcp_odts, and its mode. */
typedef struct
{
    uint32_t first_odt;
    uint32_t n_odts;
    uint32_t event;
    uint32_t prescaler;
    uint32_t prescaler_count;
    uint32_t priority;
    bool selected;
    volatile bool running;
} xcp_daq_list_t;

static bool xcp_connected;
static uint32_t xcp_event_period_us;
static uint32_t xcp_mta;

static uint32_t xcp_rx_count;
static uint32_t xcp_rx_length;
static uint32_t xcp_rx_last_event;      /* xcp_events at the last byte received */
static volatile uint32_t xcp_events;    /* events since init (the receive clock) */

static uint8_t xcp_response[XCP_MAX_CTO];
static uint8_t xcp_tx[XCP_TX_BUFFER];
static uint32_t xcp_tx_head;            /* bytes queued (free-running) */
static uint32_t xcp_tx_tail;            /* bytes sent (free-running) */
static uint16_t xcp_tx_counter;         /* SxI frame counter of the slave */

static xcp_daq_list_t xcp_daq[XCP_MAX_DAQ];
static xcp_odt_t xcp_odts[XCP_MAX_ODT];
static xcp_odt_entry_t xcp_entries[XCP_MAX_ODT_ENTRIES];
static uint32_t xcp_n_daq;
static uint32_t xcp_n_odts;
static uint32_t xcp_n_entries;
static uint32_t xcp_daq_ptr;            /* absolute entry index of SET_DAQ_PTR / WRITE_DAQ */
static uint32_t xcp_daq_ptr_end;        /* end of the ODT the pointer is in */
static volatile bool xcp_daq_running;

static uint8_t xcp_dto[XCP_DTO_QUEUE][XCP_MAX_DTO];
static uint32_t xcp_dto_length[XCP_DTO_QUEUE];
static volatile uint32_t xcp_dto_head;  /* written by the event (interrupt) */
static volatile uint32_t xcp_dto_tail;  /* written by the main loop */
static volatile uint32_t xcp_dto_lost;

static uint16_t xcp_get_u16(const uint8_t *src);
static uint32_t xcp_get_u32(const uint8_t *src);
static void xcp_put_u16(uint8_t *dst, uint32_t value);
static bool xcp_ram_range(uint32_t address, uint32_t length);
static uint32_t xcp_error(uint8_t code);
static uint32_t xcp_ok(void);
static void xcp_daq_stop_all(void);
static void xcp_daq_free(void);
static uint32_t xcp_cmd_connect(void);
static uint32_t xcp_cmd_get_status(void);
static uint32_t xcp_cmd_get_comm_mode_info(void);
static uint32_t xcp_cmd_set_mta(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_read(uint32_t address, uint32_t n);
static uint32_t xcp_cmd_upload(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_short_upload(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_download(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_alloc_daq(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_alloc_odt(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_alloc_odt_entry(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_set_daq_ptr(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_write_daq(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_clear_daq_list(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_set_daq_list_mode(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_get_daq_list_mode(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_start_stop_daq_list(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_start_stop_synch(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_cmd_get_daq_processor_info(void);
static uint32_t xcp_cmd_get_daq_resolution_info(void);
static uint32_t xcp_cmd_get_daq_event_info(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_command(const uint8_t *cmd, uint32_t length);
static uint32_t xcp_daq_command(const uint8_t *cmd, uint32_t length);
static void xcp_rx_byte(uint8_t byte);
static uint32_t xcp_tx_free(void);
static void xcp_tx_put(uint8_t byte);
static void xcp_tx_frame(const uint8_t *packet, uint32_t length);
static void xcp_tx_pump(void);
static void xcp_queue_dtos(void);
static void xcp_sample_odt(uint32_t pid, const xcp_odt_t *odt);

/* ------------------------------------------------------------------ helpers */

static uint16_t xcp_get_u16(const uint8_t *src)
{
    return (uint16_t)((uint16_t)src[0] | (uint16_t)((uint16_t)src[1] << 8u));
}

static uint32_t xcp_get_u32(const uint8_t *src)
{
    return (uint32_t)src[0] | ((uint32_t)src[1] << 8u) | ((uint32_t)src[2] << 16u)
           | ((uint32_t)src[3] << 24u);
}

static void xcp_put_u16(uint8_t *dst, uint32_t value)
{
    dst[0] = (uint8_t)(value & 0xFFu);
    dst[1] = (uint8_t)((value >> 8u) & 0xFFu);
}

/* [address, address + length) lies in RAM */
static bool xcp_ram_range(uint32_t address, uint32_t length)
{
    return (address >= XCP_RAM_BASE) && (length <= XCP_RAM_SIZE)
           && ((address - XCP_RAM_BASE) <= (XCP_RAM_SIZE - length));
}

static uint32_t xcp_error(uint8_t code)
{
    xcp_response[0] = XCP_PID_ERR;
    xcp_response[1] = code;
    return 2u;
}

static uint32_t xcp_ok(void)
{
    xcp_response[0] = XCP_PID_RES;
    return 1u;
}

static void xcp_daq_stop_all(void)
{
    uint32_t i;
    xcp_daq_running = false;
    for (i = 0u; i < XCP_MAX_DAQ; i++)
    {
        xcp_daq[i].running = false;
        xcp_daq[i].selected = false;
    }
}

static void xcp_daq_free(void)
{
    xcp_daq_stop_all();
    xcp_n_daq = 0u;
    xcp_n_odts = 0u;
    xcp_n_entries = 0u;
    xcp_daq_ptr = 0u;
    xcp_daq_ptr_end = 0u;
}

/* ------------------------------------------------------------ session commands */

static uint32_t xcp_cmd_connect(void)
{
    xcp_connected = true;
    xcp_response[0] = XCP_PID_RES;
    xcp_response[1] = XCP_RESOURCE_CAL_PAG | XCP_RESOURCE_DAQ;
    xcp_response[2] = XCP_COMM_MODE_OPTIONAL;
    xcp_response[3] = (uint8_t)XCP_MAX_CTO;
    xcp_put_u16(&xcp_response[4], XCP_MAX_DTO);
    xcp_response[6] = XCP_PROTOCOL_VERSION;
    xcp_response[7] = XCP_TRANSPORT_VERSION;
    return 8u;
}

static uint32_t xcp_cmd_get_status(void)
{
    xcp_response[0] = XCP_PID_RES;
    xcp_response[1] = xcp_daq_running ? XCP_SESSION_DAQ_RUNNING : 0u;
    xcp_response[2] = 0u;                      /* no resource protected */
    xcp_response[3] = 0u;
    xcp_put_u16(&xcp_response[4], 0u);         /* session configuration id */
    return 6u;
}

static uint32_t xcp_cmd_get_comm_mode_info(void)
{
    xcp_response[0] = XCP_PID_RES;
    xcp_response[1] = 0u;
    xcp_response[2] = 0u;                      /* COMM_MODE_OPTIONAL: no block, no interleaved mode */
    xcp_response[3] = 0u;
    xcp_response[4] = 0u;                      /* MAX_BS */
    xcp_response[5] = 0u;                      /* MIN_ST */
    xcp_response[6] = 0u;                      /* QUEUE_SIZE */
    xcp_response[7] = XCP_DRIVER_VERSION;
    return 8u;
}

/* ---------------------------------------------------------- memory commands */

static uint32_t xcp_cmd_set_mta(const uint8_t *cmd, uint32_t length)
{
    uint32_t n;
    if (length < 8u)
    {
        n = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else
    {
        xcp_mta = xcp_get_u32(&cmd[4]);
        n = xcp_ok();
    }
    return n;
}

/* n bytes from address into the response, read with interrupts masked (one sample
   of a multi-byte value) */
static uint32_t xcp_read(uint32_t address, uint32_t n)
{
    uint32_t out;
    uint32_t i;
    if ((n == 0u) || (n > (XCP_MAX_CTO - 1u)))
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else if (!xcp_ram_range(address, n))
    {
        out = xcp_error(XCP_ERR_ACCESS_DENIED);
    }
    else
    {
        xcp_response[0] = XCP_PID_RES;
        fw_cpu_irq_disable();
        for (i = 0u; i < n; i++)
        {
            xcp_response[1u + i] = xcp_mem_ram[(address - XCP_RAM_BASE) + i];
        }
        fw_cpu_irq_enable();
        xcp_mta = address + n;
        out = 1u + n;
    }
    return out;
}

static uint32_t xcp_cmd_upload(const uint8_t *cmd, uint32_t length)
{
    uint32_t n;
    if (length < 2u)
    {
        n = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else
    {
        n = xcp_read(xcp_mta, (uint32_t)cmd[1]);
    }
    return n;
}

static uint32_t xcp_cmd_short_upload(const uint8_t *cmd, uint32_t length)
{
    uint32_t n;
    if (length < 8u)
    {
        n = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else
    {
        n = xcp_read(xcp_get_u32(&cmd[4]), (uint32_t)cmd[1]);
    }
    return n;
}

/* written with interrupts masked: a control step sees the old or the new value */
static uint32_t xcp_cmd_download(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    uint32_t i;
    const uint32_t n = (length >= 2u) ? (uint32_t)cmd[1] : 0u;
    if ((length < 2u) || (n == 0u) || (n > (XCP_MAX_CTO - 2u)) || (length < (2u + n)))
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (!xcp_ram_range(xcp_mta, n))
    {
        out = xcp_error(XCP_ERR_ACCESS_DENIED);
    }
    else
    {
        fw_cpu_irq_disable();
        for (i = 0u; i < n; i++)
        {
            xcp_mem_ram[(xcp_mta - XCP_RAM_BASE) + i] = cmd[2u + i];
        }
        fw_cpu_irq_enable();
        xcp_mta = xcp_mta + n;
        out = xcp_ok();
    }
    return out;
}

/* ------------------------------------------------------------- DAQ commands */

static uint32_t xcp_cmd_alloc_daq(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t count = (length >= 4u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    if (length < 4u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (xcp_n_odts != 0u)
    {
        out = xcp_error(XCP_ERR_SEQUENCE);
    }
    else if (count > XCP_MAX_DAQ)
    {
        out = xcp_error(XCP_ERR_MEMORY_OVERFLOW);
    }
    else
    {
        uint32_t i;
        xcp_daq_stop_all();
        for (i = 0u; i < count; i++)
        {
            xcp_daq[i].first_odt = 0u;
            xcp_daq[i].n_odts = 0u;
            xcp_daq[i].event = 0u;
            xcp_daq[i].prescaler = 1u;
            xcp_daq[i].prescaler_count = 0u;
            xcp_daq[i].priority = 0u;
        }
        xcp_n_daq = count;
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_alloc_odt(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t daq = (length >= 5u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    const uint32_t count = (length >= 5u) ? (uint32_t)cmd[4] : 0u;
    if (length < 5u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if ((daq >= xcp_n_daq) || (xcp_n_entries != 0u) || (xcp_daq[daq].n_odts != 0u))
    {
        out = xcp_error(XCP_ERR_SEQUENCE);
    }
    else if (count > (XCP_MAX_ODT - xcp_n_odts))
    {
        out = xcp_error(XCP_ERR_MEMORY_OVERFLOW);
    }
    else
    {
        uint32_t i;
        for (i = 0u; i < count; i++)
        {
            xcp_odts[xcp_n_odts + i].first_entry = 0u;
            xcp_odts[xcp_n_odts + i].n_entries = 0u;
        }
        xcp_daq[daq].first_odt = xcp_n_odts;
        xcp_daq[daq].n_odts = count;
        xcp_n_odts = xcp_n_odts + count;
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_alloc_odt_entry(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t daq = (length >= 6u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    const uint32_t odt = (length >= 6u) ? (uint32_t)cmd[4] : 0u;
    const uint32_t count = (length >= 6u) ? (uint32_t)cmd[5] : 0u;
    if (length < 6u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if ((daq >= xcp_n_daq) || (odt >= xcp_daq[daq].n_odts)
             || (xcp_odts[xcp_daq[daq].first_odt + odt].n_entries != 0u))
    {
        out = xcp_error(XCP_ERR_SEQUENCE);
    }
    else if (count > (XCP_MAX_ODT_ENTRIES - xcp_n_entries))
    {
        out = xcp_error(XCP_ERR_MEMORY_OVERFLOW);
    }
    else
    {
        uint32_t i;
        xcp_odt_t *const o = &xcp_odts[xcp_daq[daq].first_odt + odt];
        for (i = 0u; i < count; i++)
        {
            xcp_entries[xcp_n_entries + i].address = 0u;
            xcp_entries[xcp_n_entries + i].size = 0u;
        }
        o->first_entry = xcp_n_entries;
        o->n_entries = count;
        xcp_n_entries = xcp_n_entries + count;
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_set_daq_ptr(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t daq = (length >= 6u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    const uint32_t odt = (length >= 6u) ? (uint32_t)cmd[4] : 0u;
    const uint32_t entry = (length >= 6u) ? (uint32_t)cmd[5] : 0u;
    if (length < 6u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (xcp_daq_running)
    {
        out = xcp_error(XCP_ERR_SEQUENCE);
    }
    else if ((daq >= xcp_n_daq) || (odt >= xcp_daq[daq].n_odts)
             || (entry >= xcp_odts[xcp_daq[daq].first_odt + odt].n_entries))
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else
    {
        const xcp_odt_t *const o = &xcp_odts[xcp_daq[daq].first_odt + odt];
        xcp_daq_ptr = o->first_entry + entry;
        xcp_daq_ptr_end = o->first_entry + o->n_entries;
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_write_daq(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t bit_offset = (length >= 8u) ? (uint32_t)cmd[1] : 0u;
    const uint32_t size = (length >= 8u) ? (uint32_t)cmd[2] : 0u;
    const uint32_t address = (length >= 8u) ? xcp_get_u32(&cmd[4]) : 0u;
    if (length < 8u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (xcp_daq_ptr >= xcp_daq_ptr_end)
    {
        out = xcp_error(XCP_ERR_DAQ_CONFIG);
    }
    else if ((bit_offset != 0xFFu) || (size == 0u) || (size > XCP_MAX_ODT_ENTRY_SIZE))
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else if (!xcp_ram_range(address, size))
    {
        out = xcp_error(XCP_ERR_ACCESS_DENIED);
    }
    else
    {
        xcp_entries[xcp_daq_ptr].address = address;
        xcp_entries[xcp_daq_ptr].size = size;
        xcp_daq_ptr = xcp_daq_ptr + 1u;
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_clear_daq_list(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t daq = (length >= 4u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    if (length < 4u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (daq >= xcp_n_daq)
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else
    {
        uint32_t odt;
        xcp_daq[daq].running = false;
        xcp_daq[daq].selected = false;
        for (odt = 0u; odt < xcp_daq[daq].n_odts; odt++)
        {
            const xcp_odt_t *const o = &xcp_odts[xcp_daq[daq].first_odt + odt];
            uint32_t e;
            for (e = 0u; e < o->n_entries; e++)
            {
                xcp_entries[o->first_entry + e].size = 0u;
            }
        }
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_set_daq_list_mode(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t mode = (length >= 8u) ? (uint32_t)cmd[1] : 0u;
    const uint32_t daq = (length >= 8u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    const uint32_t event = (length >= 8u) ? (uint32_t)xcp_get_u16(&cmd[4]) : 0u;
    const uint32_t prescaler = (length >= 8u) ? (uint32_t)cmd[6] : 0u;
    if (length < 8u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if ((daq >= xcp_n_daq) || (event >= XCP_MAX_EVENT_CHANNEL))
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else if (mode != 0u)
    {
        out = xcp_error(XCP_ERR_MODE_NOT_VALID);  /* no timestamp, STIM, PID_OFF, alternating */
    }
    else if (xcp_daq[daq].running)
    {
        out = xcp_error(XCP_ERR_SEQUENCE);
    }
    else
    {
        xcp_daq[daq].event = event;
        xcp_daq[daq].prescaler = (prescaler == 0u) ? 1u : prescaler;
        xcp_daq[daq].prescaler_count = 0u;
        xcp_daq[daq].priority = (uint32_t)cmd[7];
        out = xcp_ok();
    }
    return out;
}

static uint32_t xcp_cmd_get_daq_list_mode(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t daq = (length >= 4u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    if (length < 4u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (daq >= xcp_n_daq)
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else
    {
        xcp_response[0] = XCP_PID_RES;
        xcp_response[1] = (xcp_daq[daq].selected ? XCP_DAQ_MODE_SELECTED : 0u)
                          | (xcp_daq[daq].running ? XCP_DAQ_MODE_RUNNING : 0u);
        xcp_response[2] = 0u;
        xcp_response[3] = 0u;
        xcp_put_u16(&xcp_response[4], xcp_daq[daq].event);
        xcp_response[6] = (uint8_t)(xcp_daq[daq].prescaler & 0xFFu);
        xcp_response[7] = (uint8_t)(xcp_daq[daq].priority & 0xFFu);
        out = 8u;
    }
    return out;
}

static uint32_t xcp_cmd_start_stop_daq_list(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t mode = (length >= 4u) ? (uint32_t)cmd[1] : 0u;
    const uint32_t daq = (length >= 4u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    if (length < 4u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (daq >= xcp_n_daq)
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else if (mode > 2u)
    {
        out = xcp_error(XCP_ERR_MODE_NOT_VALID);
    }
    else
    {
        if (mode == 0u)
        {
            xcp_daq[daq].running = false;
        }
        else if (mode == 1u)
        {
            xcp_daq[daq].prescaler_count = 0u;
            xcp_daq[daq].running = true;
            xcp_daq_running = true;
        }
        else
        {
            xcp_daq[daq].selected = true;
        }
        xcp_response[0] = XCP_PID_RES;
        xcp_response[1] = (uint8_t)(xcp_daq[daq].first_odt & 0xFFu);  /* FIRST_PID */
        out = 2u;
    }
    return out;
}

static uint32_t xcp_cmd_start_stop_synch(const uint8_t *cmd, uint32_t length)
{
    uint32_t out;
    const uint32_t mode = (length >= 2u) ? (uint32_t)cmd[1] : 0xFFu;
    if (length < 2u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (mode == 0u)
    {
        xcp_daq_stop_all();
        out = xcp_ok();
    }
    else if ((mode == 1u) || (mode == 2u))
    {
        uint32_t i;
        bool any = false;
        for (i = 0u; i < xcp_n_daq; i++)
        {
            if (xcp_daq[i].selected)
            {
                xcp_daq[i].prescaler_count = 0u;
                xcp_daq[i].running = (mode == 1u);
                xcp_daq[i].selected = false;
            }
            else
            {
                /* not selected: unchanged */
            }
            any = any || xcp_daq[i].running;
        }
        xcp_daq_running = any;
        out = xcp_ok();
    }
    else
    {
        out = xcp_error(XCP_ERR_MODE_NOT_VALID);
    }
    return out;
}

static uint32_t xcp_cmd_get_daq_processor_info(void)
{
    xcp_response[0] = XCP_PID_RES;
    xcp_response[1] = XCP_DAQ_PROPERTY_DYNAMIC | XCP_DAQ_PROPERTY_PRESCALER;
    xcp_put_u16(&xcp_response[2], XCP_MAX_DAQ);
    xcp_put_u16(&xcp_response[4], XCP_MAX_EVENT_CHANNEL);
    xcp_response[6] = 0u;                      /* MIN_DAQ: no predefined lists */
    xcp_response[7] = 0u;                      /* DAQ_KEY_BYTE */
    return 8u;
}

static uint32_t xcp_cmd_get_daq_resolution_info(void)
{
    xcp_response[0] = XCP_PID_RES;
    xcp_response[1] = 1u;                      /* granularity of DAQ entries: byte */
    xcp_response[2] = (uint8_t)XCP_MAX_ODT_ENTRY_SIZE;
    xcp_response[3] = 1u;                      /* STIM granularity */
    xcp_response[4] = 0u;                      /* no STIM */
    xcp_response[5] = 0u;                      /* no timestamps */
    xcp_put_u16(&xcp_response[6], 0u);
    return 8u;
}

static uint32_t xcp_cmd_get_daq_event_info(const uint8_t *cmd, uint32_t length)
{
    /* the cycle in the coarsest unit that gives it exactly (10^unit ns), at most 255 */
    static const uint32_t unit_us[4] = { 1000u, 100u, 10u, 1u };
    static const uint8_t unit_code[4] = { 6u, 5u, 4u, 3u };
    uint32_t out;
    const uint32_t event = (length >= 4u) ? (uint32_t)xcp_get_u16(&cmd[2]) : 0u;
    if (length < 4u)
    {
        out = xcp_error(XCP_ERR_CMD_SYNTAX);
    }
    else if (event >= XCP_MAX_EVENT_CHANNEL)
    {
        out = xcp_error(XCP_ERR_OUT_OF_RANGE);
    }
    else
    {
        uint32_t i;
        uint32_t cycle = 0u;
        uint8_t unit = 0u;
        for (i = 0u; i < 4u; i++)
        {
            if ((cycle == 0u) && ((xcp_event_period_us % unit_us[i]) == 0u)
                && ((xcp_event_period_us / unit_us[i]) <= 255u))
            {
                cycle = xcp_event_period_us / unit_us[i];
                unit = unit_code[i];
            }
            else
            {
                /* a coarser unit fits, or this one does not */
            }
        }
        xcp_response[0] = XCP_PID_RES;
        xcp_response[1] = XCP_EVENT_PROPERTY_DAQ;
        xcp_response[2] = (uint8_t)XCP_MAX_DAQ;
        xcp_response[3] = 0u;                  /* no name to upload */
        xcp_response[4] = (uint8_t)(cycle & 0xFFu);
        xcp_response[5] = unit;
        xcp_response[6] = 0u;                  /* priority */
        out = 7u;
    }
    return out;
}

/* ------------------------------------------------------------ command processor */

static uint32_t xcp_daq_command(const uint8_t *cmd, uint32_t length)
{
    uint32_t n;
    switch (cmd[0])
    {
    case XCP_CMD_FREE_DAQ:
        xcp_daq_free();
        n = xcp_ok();
        break;
    case XCP_CMD_ALLOC_DAQ:
        n = xcp_cmd_alloc_daq(cmd, length);
        break;
    case XCP_CMD_ALLOC_ODT:
        n = xcp_cmd_alloc_odt(cmd, length);
        break;
    case XCP_CMD_ALLOC_ODT_ENTRY:
        n = xcp_cmd_alloc_odt_entry(cmd, length);
        break;
    case XCP_CMD_SET_DAQ_PTR:
        n = xcp_cmd_set_daq_ptr(cmd, length);
        break;
    case XCP_CMD_WRITE_DAQ:
        n = xcp_cmd_write_daq(cmd, length);
        break;
    case XCP_CMD_CLEAR_DAQ_LIST:
        n = xcp_cmd_clear_daq_list(cmd, length);
        break;
    case XCP_CMD_SET_DAQ_LIST_MODE:
        n = xcp_cmd_set_daq_list_mode(cmd, length);
        break;
    case XCP_CMD_GET_DAQ_LIST_MODE:
        n = xcp_cmd_get_daq_list_mode(cmd, length);
        break;
    case XCP_CMD_START_STOP_DAQ_LIST:
        n = xcp_cmd_start_stop_daq_list(cmd, length);
        break;
    case XCP_CMD_START_STOP_SYNCH:
        n = xcp_cmd_start_stop_synch(cmd, length);
        break;
    case XCP_CMD_GET_DAQ_PROCESSOR_INFO:
        n = xcp_cmd_get_daq_processor_info();
        break;
    case XCP_CMD_GET_DAQ_RESOLUTION_INFO:
        n = xcp_cmd_get_daq_resolution_info();
        break;
    case XCP_CMD_GET_DAQ_EVENT_INFO:
        n = xcp_cmd_get_daq_event_info(cmd, length);
        break;
    default:
        n = xcp_error(XCP_ERR_CMD_UNKNOWN);
        break;
    }
    return n;
}

/* one command packet -> bytes of the response in xcp_response (0: no response) */
static uint32_t xcp_command(const uint8_t *cmd, uint32_t length)
{
    uint32_t n;
    if (cmd[0] == XCP_CMD_CONNECT)
    {
        n = xcp_cmd_connect();
    }
    else if (!xcp_connected)
    {
        n = 0u;                                /* not connected: only CONNECT is answered */
    }
    else
    {
        switch (cmd[0])
        {
        case XCP_CMD_DISCONNECT:
            xcp_daq_stop_all();
            xcp_connected = false;
            n = xcp_ok();
            break;
        case XCP_CMD_GET_STATUS:
            n = xcp_cmd_get_status();
            break;
        case XCP_CMD_SYNCH:
            n = xcp_error(XCP_ERR_CMD_SYNCH);
            break;
        case XCP_CMD_GET_COMM_MODE_INFO:
            n = xcp_cmd_get_comm_mode_info();
            break;
        case XCP_CMD_SET_MTA:
            n = xcp_cmd_set_mta(cmd, length);
            break;
        case XCP_CMD_UPLOAD:
            n = xcp_cmd_upload(cmd, length);
            break;
        case XCP_CMD_SHORT_UPLOAD:
            n = xcp_cmd_short_upload(cmd, length);
            break;
        case XCP_CMD_DOWNLOAD:
            n = xcp_cmd_download(cmd, length);
            break;
        default:
            n = xcp_daq_command(cmd, length);
            break;
        }
    }
    return n;
}

/* ---------------------------------------------------------------- transport */

static void xcp_rx_byte(uint8_t byte)
{
    static uint8_t xcp_rx_frame[XCP_SXI_HEADER + XCP_MAX_CTO];
    xcp_rx_frame[xcp_rx_count] = byte;
    xcp_rx_count = xcp_rx_count + 1u;
    if (xcp_rx_count == XCP_SXI_HEADER)
    {
        xcp_rx_length = (uint32_t)xcp_get_u16(xcp_rx_frame);
        if ((xcp_rx_length == 0u) || (xcp_rx_length > XCP_MAX_CTO))
        {
            xcp_rx_count = 0u;                 /* not a command frame: drop it */
        }
        else
        {
            /* the packet follows */
        }
    }
    else if ((xcp_rx_count > XCP_SXI_HEADER) && (xcp_rx_count == (XCP_SXI_HEADER + xcp_rx_length)))
    {
        const uint32_t n = xcp_command(&xcp_rx_frame[XCP_SXI_HEADER], xcp_rx_length);
        if (n > 0u)
        {
            xcp_tx_frame(xcp_response, n);
        }
        else
        {
            /* no response */
        }
        xcp_rx_count = 0u;
    }
    else
    {
        /* header or packet incomplete */
    }
}

static uint32_t xcp_tx_free(void)
{
    return XCP_TX_BUFFER - (xcp_tx_head - xcp_tx_tail);
}

static void xcp_tx_put(uint8_t byte)
{
    xcp_tx[xcp_tx_head % XCP_TX_BUFFER] = byte;
    xcp_tx_head = xcp_tx_head + 1u;
}

/* queue one frame; waits for room (the UART keeps sending) */
static void xcp_tx_frame(const uint8_t *packet, uint32_t length)
{
    uint32_t i;
    while (xcp_tx_free() < (XCP_SXI_HEADER + length))
    {
        xcp_tx_pump();
    }
    xcp_tx_put((uint8_t)(length & 0xFFu));
    xcp_tx_put((uint8_t)((length >> 8u) & 0xFFu));
    xcp_tx_put((uint8_t)(xcp_tx_counter & 0xFFu));
    xcp_tx_put((uint8_t)((xcp_tx_counter >> 8u) & 0xFFu));
    xcp_tx_counter = (uint16_t)(xcp_tx_counter + 1u);
    for (i = 0u; i < length; i++)
    {
        xcp_tx_put(packet[i]);
    }
}

static void xcp_tx_pump(void)
{
    while ((xcp_tx_head != xcp_tx_tail) && uart_cmsdk_can_send())
    {
        uart_cmsdk_send(xcp_tx[xcp_tx_tail % XCP_TX_BUFFER]);
        xcp_tx_tail = xcp_tx_tail + 1u;
    }
}

/* move the DTOs the events queued into the transmit buffer, while it has room */
static void xcp_queue_dtos(void)
{
    bool room = true;
    while ((xcp_dto_tail != xcp_dto_head) && room)
    {
        const uint32_t slot = xcp_dto_tail % XCP_DTO_QUEUE;
        if (xcp_tx_free() >= (XCP_SXI_HEADER + xcp_dto_length[slot]))
        {
            xcp_tx_frame(xcp_dto[slot], xcp_dto_length[slot]);
            xcp_dto_tail = xcp_dto_tail + 1u;
        }
        else
        {
            room = false;
        }
    }
}

/* ---------------------------------------------------------------------- DAQ */

static void xcp_sample_odt(uint32_t pid, const xcp_odt_t *odt)
{
    const uint32_t head = xcp_dto_head;
    if ((head - xcp_dto_tail) >= XCP_DTO_QUEUE)
    {
        xcp_dto_lost = xcp_dto_lost + 1u;
    }
    else
    {
        const uint32_t slot = head % XCP_DTO_QUEUE;
        uint32_t n = 1u;
        uint32_t e;
        xcp_dto[slot][0] = (uint8_t)(pid & 0xFFu);
        for (e = 0u; e < odt->n_entries; e++)
        {
            const xcp_odt_entry_t *const entry = &xcp_entries[odt->first_entry + e];
            uint32_t b;
            for (b = 0u; (b < entry->size) && (n < XCP_MAX_DTO); b++)
            {
                xcp_dto[slot][n] = xcp_mem_ram[(entry->address - XCP_RAM_BASE) + b];
                n = n + 1u;
            }
        }
        xcp_dto_length[slot] = n;
        xcp_dto_head = head + 1u;
    }
}

void xcp_slave_event(uint16_t channel)
{
    xcp_events = xcp_events + 1u;
    if (xcp_daq_running)
    {
        uint32_t i;
        for (i = 0u; i < xcp_n_daq; i++)
        {
            xcp_daq_list_t *const list = &xcp_daq[i];
            if (list->running && (list->event == (uint32_t)channel))
            {
                list->prescaler_count = list->prescaler_count + 1u;
                if (list->prescaler_count >= list->prescaler)
                {
                    uint32_t odt;
                    list->prescaler_count = 0u;
                    for (odt = 0u; odt < list->n_odts; odt++)
                    {
                        xcp_sample_odt(list->first_odt + odt, &xcp_odts[list->first_odt + odt]);
                    }
                }
                else
                {
                    /* prescaled: not this event */
                }
            }
            else
            {
                /* another channel, or stopped */
            }
        }
    }
    else
    {
        /* no DAQ list runs */
    }
}

/* ------------------------------------------------------------------- public */

void xcp_slave_init(uint32_t event_period_us)
{
    xcp_connected = false;
    xcp_event_period_us = event_period_us;
    xcp_mta = 0u;
    xcp_rx_count = 0u;
    xcp_rx_length = 0u;
    xcp_rx_last_event = 0u;
    xcp_events = 0u;
    xcp_tx_head = 0u;
    xcp_tx_tail = 0u;
    xcp_tx_counter = 0u;
    xcp_daq_free();
    xcp_dto_head = 0u;
    xcp_dto_tail = 0u;
    xcp_dto_lost = 0u;
}

void xcp_slave_poll(void)
{
    uint8_t byte = 0u;
    const uint32_t now = xcp_events;
    if (uart_cmsdk_receive(&byte))
    {
        xcp_rx_last_event = now;
        xcp_rx_byte(byte);
    }
    else if ((xcp_rx_count != 0u) && ((now - xcp_rx_last_event) > XCP_RX_TIMEOUT_EVENTS))
    {
        xcp_rx_count = 0u;                     /* incomplete frame timed out */
    }
    else
    {
        /* nothing received */
    }
    xcp_queue_dtos();
    xcp_tx_pump();
}

uint32_t xcp_slave_lost_dtos(void)
{
    return xcp_dto_lost;
}
