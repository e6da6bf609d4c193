/* String and Binary variables, Model Exchange (FMI 2.0, or 3.0 with -DFMI3; test FMU of issue 22):
 * a String input 'label' and a String parameter 'prefix' that nothing drives keep their start
 * values ("wheel", "robot"), and so does the Binary parameter 'key' (FMI 3 only, bytes 0a 0b 0c).
 *   label_len = strlen(label), prefix_len = strlen(prefix), key_sum = sum of key's bytes,
 *   y = u label_len,  der(s) = y,  tag = prefix "/" label (a String output).
 * Analytic at the start values, for a constant u:  y = 5 u, s(t) = 5 u t, key_sum = 33. */
#include <stdio.h>
#define MODEL_GUID "{2e8c4b6d-5f1a-4c3e-b7d9-0a6e8f2c4d13}"
#define NR 4
#define NI 3
#define NB 1
#define NX 1
#define NZ 0
#define NS 3
#ifdef FMI3
#define NBIN 1
#endif
enum { S, DER_S, U, Y };
enum { LABEL_LEN, PREFIX_LEN, KEY_SUM };
enum { LABEL, PREFIX, TAG };
enum { KEY };
static const unsigned STATE_VR[NX] = {S};
static const unsigned DER_VR[NX] = {DER_S};
#include "me_frame.h"

static void model_start(Model *m) {
    m->r[S] = 0.0; m->r[U] = 1.0;
    strcpy(m->s[LABEL], "wheel");
    strcpy(m->s[PREFIX], "robot");
#ifdef FMI3
    static const unsigned char key[3] = {0x0a, 0x0b, 0x0c};
    memcpy(m->bin[KEY], key, sizeof key);
    m->bin_len[KEY] = sizeof key;
#endif
}

static int model_compute(Model *m) {
    m->i[LABEL_LEN] = (int)strlen(m->s[LABEL]);
    m->i[PREFIX_LEN] = (int)strlen(m->s[PREFIX]);
    m->i[KEY_SUM] = 0;
#ifdef FMI3
    for (size_t k = 0; k < m->bin_len[KEY]; k++) m->i[KEY_SUM] += m->bin[KEY][k];
#endif
    m->r[Y] = m->r[U] * m->i[LABEL_LEN];
    m->r[DER_S] = m->r[Y];
    snprintf(m->s[TAG], FRAME_STRLEN, "%.30s/%.30s", m->s[PREFIX], m->s[LABEL]);
    return 0;
}

static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m, Event *e) { (void)m; (void)e; }

#include "me_frame.c"
