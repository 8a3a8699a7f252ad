# experiment.mk - the thesis' whole study as one resumable Makefile.
#
#   make -f experiments/experiment.mk            the full study (hours)
#   make -f experiments/experiment.mk demo       a reduced study (minutes)
#   make -f experiments/experiment.mk DATA=dir   on your own recordings
#
# For each movement: capture (or DATA) -> foot contacts -> smooth -> sync
# -> align -> floor -> features -> augmentation -> the 3-stage grid search
# -> the final net -> a rollout -> long-term metrics, a video and plots;
# then one metric table for all movements, the correlations of the metrics
# with human scores, and a Markdown report linking everything.
#
# Every step is a file target, written by rename, so an interrupted run
# (Ctrl-C, a killed job, a reboot) redoes only what had not finished, and
# the final training resumes from its last checkpoint.  The grid search is
# spread by ENGINE: make (make -j N), parallel (GNU parallel, also across
# ssh hosts) or slurm (an sbatch job array); all give identical results.
#
# See experiments/README for every variable.

SHELL = /bin/sh
.DELETE_ON_ERROR:
.SECONDARY:

# This file, while MAKEFILE_LIST still ends with it (study.mk is included
# at the end), for the recursive makes of demo and study.
EXPERIMENT_MK := $(lastword $(MAKEFILE_LIST))
EXPERIMENTS := $(patsubst %/,%,$(dir $(EXPERIMENT_MK)))
SAMPLES ?= $(EXPERIMENTS)/../samples

MOVEMENTS ?= lr-punch lr-step llrr-step llr-punch1 llr-punch2
OUT ?= experiment
# DATA=dir: dir/MOVEMENT/v0.ksk, v1.ksk (two kcap streams) and labels.txt
# (a klabel(1) label file) instead of the simulator.
DATA ?=
SIM_SECONDS ?= 120
SIM_OPTS ?=
SEED ?= 1
SMOOTH_OPTS ?=
LABEL_OPTS ?= -a
SYNC_RATE ?= 5
AUGMENT_OPTS ?=
# Options every training gets (net shape defaults are ktrain's), and
# options for the final net only.
TRAIN_OPTS ?=
FINAL_OPTS ?=
# The final net keeps this part of its windows aside to report validation
# metrics per epoch (Table 9.1's short-term columns).
VALIDATION ?= --validation-split 0.2
FOLDS ?= 3
GRID1 ?= stage1
GRID2 ?= stage2
GRID3 ?= stage3
# Thesis 8.2: dropout 0.3 and recurrent dropout 0.2 whatever stage 3 says.
OVERRIDE ?= --override-dropout
ENGINE ?= make
PARALLEL ?= parallel
PARALLEL_OPTS ?=
SLURM_OPTS ?=
ROLLOUT_SECONDS ?= 60
ROLLOUT_OPTS ?=
WINDOWS ?= 5,10,20,60
# The final net keeps its weights every KEEP_EVERY epochs (and at its
# last); each is rolled out for ROLLOUT_SECONDS and measured, for the
# long-term metrics over the epochs of Figures 9.6-9.9.
KEEP_EVERY ?= 50
# The movement each of Figures 9.1-9.9 shows, as in the thesis; a movement
# not studied gives way to the first one that is.
FIG_MOVES ?= 1=lr-punch 2=llr-punch2 3=llrr-step 4=llrr-step 5=lr-punch \
    6=llr-punch1 7=llrr-step 8=llr-punch2 9=lr-punch
# The window of the report's metric table (Table 9.1 uses 20 s).
REPORT_WINDOW ?= 20
# Human scores to correlate metrics with, and the metric table they rate.
# The defaults are the thesis' own questionnaire (Tables 11.1-11.3).
SCORES ?= $(SAMPLES)/thesis-scores.tsv
SCORED_METRICS ?= $(SAMPLES)/thesis-metrics.tsv
RENDER ?= $(shell command -v ffmpeg >/dev/null 2>&1 && echo yes)
# Push recovery (thesis 12): rollouts of PUSH_SECONDS pushed at PUSH_AT s
# by each of PUSH_SIZES (mm, or mm/s with PUSH_OPTS='--push-type impulse').
PUSH_SIZES ?= 0 100 200 400 800
PUSH_AT ?= 5
PUSH_SECONDS ?= 20
PUSH_OPTS ?=
FPS ?= 30
# More krender options for the videos (a smaller -s makes them cheaper).
RENDER_OPTS ?=

M = $(OUT)/$*
MOVES := $(MOVEMENTS:%=$(OUT)/%)

all: $(OUT)/report.md
	@echo "experiment: report in $(OUT)/report.md"

# The reduced study behind `make demo`, chosen by measurement (see the
# README): the thesis' 120 s takes, nets of 2 x 64 recurrent and 2 x 64
# dense units with a learning rate 30 times the thesis' (so they learn in
# a few epochs), a grid of 2 + 2 + 2 configurations and 2 folds of 6
# epochs, a final net of 30 epochs kept every 5, 20 s rollouts.  Nets of
# 1 x 32 units on 40 s takes froze within seconds (total body energy a
# tenth of the reference's); these keep moving over the 20 s the
# questionnaire showed.
demo:
	@$(MAKE) -f $(EXPERIMENT_MK) OUT=$(OUT) \
	    SIM_SECONDS=120 FOLDS=2 ROLLOUT_SECONDS=20 WINDOWS=5,10,20 KEEP_EVERY=5 \
	    GRID1='cell=gru,lstm' GRID2='units=64,96' GRID3='dropout=0.1,0.3' \
	    TRAIN_OPTS='--layers 2 --units 64 --dense-layers 2 --dense-units 64 --epochs 6 --patience 3 --lr 0.003' \
	    FINAL_OPTS='--epochs 30 --patience 10' AUGMENT_OPTS='-n 4 -d 1' all

# ---- recording ------------------------------------------------------------
ifeq ($(DATA),)
$(OUT)/%/v0.ksk $(OUT)/%/v1.ksk $(OUT)/%/truth.ksk &:
	@mkdir -p $(M)
	kcap --sim $* --seconds $(SIM_SECONDS) --seed $(SEED) $(SIM_OPTS) \
	    --truth $(M)/truth.ksk -o $(M)/v0.ksk -o $(M)/v1.ksk
$(OUT)/%/v0l.ksk: $(OUT)/%/v0.ksk
	klabel $(LABEL_OPTS) $< -o $@
$(OUT)/%/v1l.ksk: $(OUT)/%/v1.ksk
	klabel $(LABEL_OPTS) $< -o $@
else
$(OUT)/%/v0l.ksk: $(DATA)/%/v0.ksk $(DATA)/%/labels.txt
	@mkdir -p $(M)
	klabel -l $(DATA)/$*/labels.txt $< -o $@
$(OUT)/%/v1l.ksk: $(DATA)/%/v1.ksk
	@mkdir -p $(M)
	kcat $< -o $@
endif

# ---- cleaning and combining the two views (thesis 6.2-6.4) ---------------
$(OUT)/%/v0s.ksk: $(OUT)/%/v0l.ksk
	ksmooth $(SMOOTH_OPTS) $< -o $@
$(OUT)/%/v1s.ksk: $(OUT)/%/v1l.ksk
	ksmooth $(SMOOTH_OPTS) $< -o $@
$(OUT)/%/sync.ksk: $(OUT)/%/v0s.ksk $(OUT)/%/v1s.ksk
	ksync -r $(SYNC_RATE) $^ -o $@
$(OUT)/%/aligned.ksk: $(OUT)/%/sync.ksk
	kalign --report $(M)/align-report.tsv $< -o $@
$(OUT)/%/take.ksk: $(OUT)/%/aligned.ksk
	kfloor -w $< -o $@

# ---- training data (6.5, 6.6) ---------------------------------------------
$(OUT)/%/features.ksf: $(OUT)/%/take.ksk
	kfeat $< -o $@
$(OUT)/%/train.ksf: $(OUT)/%/features.ksf
	kaugment -s $(SEED) $(AUGMENT_OPTS) $< -o $@

# ---- the grid search (8.1) --------------------------------------------------
# Each stage emits one job per configuration and fold, runs them with the
# ENGINE, and merges their scores into the options of the stage's best
# configuration, which the next stage starts from.
define run_jobs
@n=$$(wc -l < $(1)); echo "grid: $(1): $$n jobs with $(ENGINE)"; \
	case '$(ENGINE)' in \
	make) $(MAKE) -f $(EXPERIMENTS)/jobs.mk JOBS=$(1) ;; \
	parallel) $(PARALLEL) --halt now,fail=1 $(PARALLEL_OPTS) < $(1) ;; \
	slurm) sbatch --wait --array=1-$$n $(SLURM_OPTS) $(EXPERIMENTS)/kskel-array.sh $(1) ;; \
	*) echo "experiment: unknown ENGINE '$(ENGINE)'" >&2; exit 2 ;; \
	esac
endef

$(OUT)/%/stage1.jobs: $(OUT)/%/train.ksf
	ktrain --grid '$(GRID1)' --emit-jobs --folds $(FOLDS) --job-dir $(M)/stage1 \
	    -s $(SEED) $(TRAIN_OPTS) $< > $@.tmp && mv $@.tmp $@
$(OUT)/%/stage2.jobs: $(OUT)/%/stage1.best $(OUT)/%/train.ksf
	ktrain --grid '$(GRID2)' --emit-jobs --folds $(FOLDS) --job-dir $(M)/stage2 \
	    -s $(SEED) $(TRAIN_OPTS) $$(cat $<) $(M)/train.ksf > $@.tmp && mv $@.tmp $@
$(OUT)/%/stage3.jobs: $(OUT)/%/stage2.best $(OUT)/%/train.ksf
	ktrain --grid '$(GRID3)' --emit-jobs --folds $(FOLDS) --job-dir $(M)/stage3 \
	    -s $(SEED) $(TRAIN_OPTS) $$(cat $<) $(M)/train.ksf > $@.tmp && mv $@.tmp $@
$(OUT)/%/stage1.best: $(OUT)/%/stage1.jobs
	@mkdir -p $(M)/stage1
	$(call run_jobs,$<)
	ktrain --merge --results $(M)/stage1.tsv $(M)/stage1/*.tsv > $@.tmp && mv $@.tmp $@
$(OUT)/%/stage2.best: $(OUT)/%/stage2.jobs
	@mkdir -p $(M)/stage2
	$(call run_jobs,$<)
	ktrain --merge --results $(M)/stage2.tsv $(M)/stage2/*.tsv > $@.tmp && mv $@.tmp $@
$(OUT)/%/stage3.best: $(OUT)/%/stage3.jobs
	@mkdir -p $(M)/stage3
	$(call run_jobs,$<)
	ktrain --merge $(OVERRIDE) --results $(M)/stage3.tsv $(M)/stage3/*.tsv > $@.tmp && mv $@.tmp $@

# The final net, on all of the movement's data, resumable from its
# checkpoint after an interruption; with its one-step predictions on the
# validation windows (Table 9.1's short-term columns) and its weights
# every KEEP_EVERY epochs (Figures 9.6-9.9).
$(OUT)/%/net.ksm: $(OUT)/%/stage3.best $(OUT)/%/train.ksf
	ktrain -s $(SEED) $(TRAIN_OPTS) $$(cat $<) $(FINAL_OPTS) $(VALIDATION) --log $(M)/train-log.tsv \
	    --keep-every $(KEEP_EVERY) --keep-dir $(M)/epochs --predict $(M)/pred.ksf \
	    --checkpoint $(M)/net.ckpt $$(test -f $(M)/net.ckpt && echo --resume $(M)/net.ckpt) \
	    $(M)/train.ksf -o $@
$(OUT)/%/pred.ksf: $(OUT)/%/net.ksm ;

# The direct metrics (7.1) of the one-step predictions against the data.
$(OUT)/%/direct.tsv: $(OUT)/%/pred.ksf $(OUT)/%/train.ksf
	kmetric --truth $(M)/train.ksf --model $(M)/net.ksm --name $* $< -o $@

# Each kept epoch rolled out and measured: one long-term table whose key
# is the epoch, and the same one row per epoch for kplot -t long.
$(OUT)/%/epochs-long.tsv: $(OUT)/%/net.ksm $(OUT)/%/take.ksk
	@rm -f $@.tmp; first=yes; for e in $(M)/epochs/epoch-*.ksm; do \
	    n=$${e##*/epoch-}; n=$${n%.ksm}; n=$$(expr $$n + 0); \
	    krollout -t $(ROLLOUT_SECONDS) $(ROLLOUT_OPTS) $$e $(M)/take.ksk -o $(M)/epochs/rollout.ksk && \
	    kmetric --long --ref $(M)/take.ksk --name $$n -w $(WINDOWS) $(M)/epochs/rollout.ksk \
	        -o $(M)/epochs/long.tsv || exit 1; \
	    if [ $$first = yes ]; then sed '1s/^name/epoch/' $(M)/epochs/long.tsv; \
	    else tail -n +2 $(M)/epochs/long.tsv; fi >> $@.tmp; first=no; \
	done; rm -f $(M)/epochs/rollout.ksk $(M)/epochs/long.tsv; mv $@.tmp $@
$(OUT)/%/epochs-wide.tsv: $(OUT)/%/epochs-long.tsv
	awk -f $(EXPERIMENTS)/widen.awk $< > $@.tmp && mv $@.tmp $@

# ---- rollout and metrics (7, 9) ---------------------------------------------
$(OUT)/%/rollout.ksk: $(OUT)/%/net.ksm $(OUT)/%/take.ksk
	krollout -t $(ROLLOUT_SECONDS) $(ROLLOUT_OPTS) $^ -o $@
$(OUT)/%/long.tsv: $(OUT)/%/rollout.ksk $(OUT)/%/take.ksk
	kmetric --long --ref $(M)/take.ksk --name $* -w $(WINDOWS) \
	    --curve $(M)/curve.tsv $< -o $@
$(OUT)/%/curve.tsv: $(OUT)/%/long.tsv ;
$(OUT)/%/epochs.png: $(OUT)/%/net.ksm
	kplot -t epochs -l '$* training' $(M)/train-log.tsv -o $@
# The reference as long as the rollout, so that a video lasts as long as
# the motion it shows (not the whole take).
$(OUT)/%/take-cut.ksk: $(OUT)/%/rollout.ksk $(OUT)/%/take.ksk
	last=$$(kdump $< | grep -v '^#' | tail -n 1 | cut -f 1); \
	    kdump $(M)/take.ksk | awk -F '\t' -v n="$$last" '/^#/ || $$1 <= n' | kpack -o $@
$(OUT)/%/rollout.mp4: $(OUT)/%/rollout.ksk $(OUT)/%/take-cut.ksk
	krender -T y4m -F $(FPS) $(RENDER_OPTS) $^ | ffmpeg -loglevel error -y -f yuv4mpegpipe -i - $@.tmp.mp4 && mv $@.tmp.mp4 $@

$(OUT)/%/curve.png: $(OUT)/%/long.tsv
	kplot -t epochs -x t_s -y bme_mm2,lle_mm2,tbe_mm2 -l '$*: rollout against its reference' $(M)/curve.tsv -o $@

VIDEOS = $(if $(RENDER),$(MOVES:%=%/rollout.mp4))

# Figures 9.1-9.9, each for the movement the thesis showed (FIG_MOVES):
# the validation loss beside one direct metric per epoch (9.1-9.5, from
# the training log), and one long-term metric per epoch at each window
# (9.6-9.9, from the rollouts of the kept epochs).
figmove = $(or $(filter $(patsubst $(1)=%,%,$(filter $(1)=%,$(FIG_MOVES))),$(MOVEMENTS)),$(firstword $(MOVEMENTS)))
define fig9_direct
$(OUT)/fig9-$(1).png: $(OUT)/$(call figmove,$(1))/net.ksm
	kplot -t epochs -L -y val_loss,$(2) -l 'Figure 9.$(1): $(call figmove,$(1)), $(3) per epoch' \
	    $(OUT)/$(call figmove,$(1))/train-log.tsv -o $$@
endef
$(eval $(call fig9_direct,1,tbmse_mm2,validation loss and total body error))
$(eval $(call fig9_direct,2,tbe_mm2,validation loss and total body energy))
$(eval $(call fig9_direct,3,contact_acc,validation loss and foot contact accuracy))
$(eval $(call fig9_direct,4,fse_mm2,validation loss and foot slide error))
$(eval $(call fig9_direct,5,lle_mm2,validation loss and limb length error))
define fig9_long
$(OUT)/fig9-$(1).png: $(OUT)/$(call figmove,$(1))/epochs-wide.tsv
	kplot -t long -y $(2) -l 'Figure 9.$(1): $(call figmove,$(1)), $(3) over the epochs' $$< -o $$@
endef
$(eval $(call fig9_long,6,bme,long-term body matching error))
$(eval $(call fig9_long,7,fse,long-term foot slide error))
$(eval $(call fig9_long,8,tbe,long-term total body energy (normalised)))
$(eval $(call fig9_long,9,lle,long-term limb length error))
FIG9 = $(foreach n,1 2 3 4 5 6 7 8 9,$(OUT)/fig9-$(n).png)
FIG9_NAMES = 1=total-body-error 2=total-body-energy 3=foot-contact-accuracy \
    4=foot-slide-error 5=limb-length-error 6=body-matching-error-long-term \
    7=foot-slide-error-long-term 8=total-body-energy-long-term 9=limb-length-error-long-term
fig9name = $(subst -, ,$(patsubst $(1)=%,%,$(filter $(1)=%,$(FIG9_NAMES))))
FIG9_CAPTIONS = $(foreach n,1 2 3 4 5,-F fig9-$(n).png='Figure 9.$(n): $(call figmove,$(n)), $(call fig9name,$(n)) and validation loss per epoch (computed by this run)') \
    $(foreach n,6 7 8 9,-F fig9-$(n).png='Figure 9.$(n): $(call figmove,$(n)), $(call fig9name,$(n)) per epoch at each window (computed by this run)')

# Figures 10.1-10.3: each question's mean score per movement, from SCORES
# (means as given, or averaged over the raters of a per-rating table).
$(OUT)/score-means.tsv: $(SCORES)
	@mkdir -p $(OUT)
	awk -f $(EXPERIMENTS)/means.awk $< > $@.tmp && mv $@.tmp $@
define fig10
$(OUT)/fig10-$(1).png: $(OUT)/score-means.tsv
	gnuplot -e "in='$$<'; col='$(2)'; title='Figure 10.$(1): $(3)'; out='$$@.tmp.png'" \
	    $(EXPERIMENTS)/fig10.gp && mv $$@.tmp.png $$@
endef
$(eval $(call fig10,1,sim,how similar is the animation to the reference video?))
$(eval $(call fig10,2,slide,how much foot sliding is seen from the front view?))
$(eval $(call fig10,3,nat,does the animation feel natural?))
FIG10 = $(OUT)/fig10-1.png $(OUT)/fig10-2.png $(OUT)/fig10-3.png

# A body people can judge (thesis 12): the rollout half way through over
# its reference as shaded bodies (krender -b), and with RENDER its video.
BODY ?= $(shell command -v krender >/dev/null 2>&1 && echo yes)
$(OUT)/%/body.png: $(OUT)/%/rollout.ksk $(OUT)/%/take.ksk
	krender -b -c -F $(FPS) -n $$(awk 'BEGIN { print int($(ROLLOUT_SECONDS) * $(FPS) / 2) }') $^ -o $@
$(OUT)/%/rollout-body.mp4: $(OUT)/%/rollout.ksk $(OUT)/%/take.ksk
	krender -b -T y4m -F $(FPS) $^ | ffmpeg -loglevel error -y -f yuv4mpegpipe -i - $@.tmp.mp4 && mv $@.tmp.mp4 $@
BODIES = $(if $(BODY),$(MOVES:%=%/body.png)) $(if $(and $(BODY),$(RENDER)),$(MOVES:%=%/rollout-body.mp4))

# ---- push recovery (thesis 12) ---------------------------------------------
# One pushed rollout per size, its recovery (kmetric --recovery), and one
# table of every movement's recovery time against push size, plotted with
# a curve per movement (gaps where it did not recover).
$(OUT)/%/recovery.tsv: $(OUT)/%/net.ksm $(OUT)/%/take.ksk
	for s in $(PUSH_SIZES); do \
	    krollout -t $(PUSH_SECONDS) $(ROLLOUT_OPTS) --push $(PUSH_AT) --push-size $$s $(PUSH_OPTS) \
	        $(M)/net.ksm $(M)/take.ksk -o $(M)/push-$$s.ksk && \
	    kmetric --long --ref $(M)/take.ksk -w $(PUSH_SECONDS) --name $*/$$s --push-at $(PUSH_AT) \
	        --recovery $(M)/push-$$s.tsv -o /dev/null $(M)/push-$$s.ksk || exit 1; \
	done
	for s in $(PUSH_SIZES); do echo "$(M)/push-$$s.tsv $$s"; done | \
	    awk -v mv=$* -f $(EXPERIMENTS)/recovery.awk > $@.tmp && mv $@.tmp $@
$(OUT)/recovery.tsv: $(MOVES:%=%/recovery.tsv)
	{ head -n 1 $<; for f in $^; do tail -n +2 $$f; done; } > $@.tmp && mv $@.tmp $@
$(OUT)/recovery.png: $(OUT)/recovery.tsv
	kplot -t epochs -x push_size -y recovery_s -b movement \
	    -l 'Recovery time (s) against push size, pushed at $(PUSH_AT) s' $< -o $@

# ---- the foot-contact classifier (thesis 12, kcontact) ----------------------
# A classifier trained on every movement's labelled take (at its rate,
# SYNC_RATE, so one sample of its windows a frame apart: 200 ms at 5 Hz;
# kcontact refuses takes whose rate cannot give its spacing), and each
# rollout's foot slide over REPORT_WINDOW s again, its contacts from the
# classifier rather than from the net's own contact channels: rows
# 'kcontact: MOVEMENT' of the report's metric table.  A window of 3
# samples scores best at 5 Hz of 3, 5 and 7 on the Bandai-Namco takes:
# TRAIN_OPTS5='--period-ms 200 --half N' sh experiments/contact.sh.
CONTACT_OPTS ?= --half 1
$(OUT)/contact.ksm: $(MOVES:%=%/take.ksk)
	kcontact train --period-ms $$(awk 'BEGIN { print 1000 / $(SYNC_RATE) }') \
	    $(CONTACT_OPTS) -s $(SEED) -o $@ $^
$(OUT)/%/contact-long.tsv: $(OUT)/%/rollout.ksk $(OUT)/%/take.ksk $(OUT)/contact.ksm
	kmetric --long --ref $(M)/take.ksk --contact-model $(OUT)/contact.ksm \
	    -w $(REPORT_WINDOW) --name 'kcontact: $*' $< -o $@
# ... and how often the net's own contacts agree with the classifier's,
# over the whole rollout (kmetric's ca with the net's as the truth).
$(OUT)/%/contact-agree.tsv: $(OUT)/%/rollout.ksk $(OUT)/contact.ksm
	kmetric --truth $< --contact-model $(OUT)/contact.ksm --name 'kcontact: $*' $< -o $@
$(OUT)/contact.tsv: $(MOVES:%=%/contact-long.tsv) $(MOVES:%=%/contact-agree.tsv)
	awk -v w=$(REPORT_WINDOW) 'BEGIN { FS = OFS = "\t"; print "name", "fse_" w "s_mm2", "ca_net" } \
	    FNR == 1 { for (i = 1; i <= NF; i++) { if ($$i ~ /^fse_[0-9p]+hz_mm2$$/) c = i; if ($$i == "ca") a = i }; next } \
	    FILENAME ~ /contact-long/ { fse[$$1] = $$c; key[++n] = $$1; next } { ca[$$1] = $$a } \
	    END { for (i = 1; i <= n; i++) print key[i], fse[key[i]], ca[key[i]] }' $^ > $@.tmp && mv $@.tmp $@

# Figures 11.1-11.3: the metric that predicts each human score best.
$(OUT)/fig11-1.png: $(SCORED_METRICS) $(SCORES)
	@mkdir -p $(OUT)
	kplot -x BME -y sim -s $(SCORES) -l 'Similarity score' $(SCORED_METRICS) -o $@
$(OUT)/fig11-2.png: $(SCORED_METRICS) $(SCORES)
	@mkdir -p $(OUT)
	kplot -x FSE_XY -y slide -s $(SCORES) -l 'Foot slide score' $(SCORED_METRICS) -o $@
$(OUT)/fig11-3.png: $(SCORED_METRICS) $(SCORES)
	@mkdir -p $(OUT)
	kplot -x LLE -y nat -s $(SCORES) -l 'Naturalness score' $(SCORED_METRICS) -o $@
FIGURES = $(OUT)/fig11-1.png $(OUT)/fig11-2.png $(OUT)/fig11-3.png

# ---- the tables and the report -----------------------------------------------
$(OUT)/metrics.tsv: $(MOVES:%=%/long.tsv)
	{ head -n 1 $<; for f in $^; do tail -n +2 $$f; done; } > $@.tmp && mv $@.tmp $@
# Table 9.1: the final epoch's validation metrics beside the long-term
# ones over REPORT_WINDOW seconds, one row per movement.
$(OUT)/%/table91.tsv: $(OUT)/%/long.tsv $(OUT)/%/direct.tsv $(OUT)/%/net.ksm
	awk -v name=$* -v w=$(REPORT_WINDOW) -f $(EXPERIMENTS)/table91.awk \
	    $(M)/train-log.tsv $(M)/direct.tsv $< > $@.tmp && mv $@.tmp $@
$(OUT)/table91.tsv: $(MOVES:%=%/table91.tsv)
	{ head -n 1 $<; for f in $^; do tail -n +2 $$f; done; } > $@.tmp && mv $@.tmp $@

$(OUT)/correlations.tsv: $(SCORED_METRICS) $(SCORES)
	@mkdir -p $(OUT)
	kcorr -s $(SCORES) $(SCORED_METRICS) -o $@
# Where each number comes from: Table 9.1 and Figures 9.x are this run's;
# Table 11.4 and Figures 10.x and 11.x are those of SCORES and
# SCORED_METRICS, by default the thesis' published data points.
SCORES_SOURCE = $(if $(filter $(SAMPLES)/thesis-scores.tsv,$(SCORES)),the questionnaire of the thesis (its Tables 11.1-11.3),$(notdir $(SCORES)))
METRICS_SOURCE = $(if $(filter $(SAMPLES)/thesis-metrics.tsv,$(SCORED_METRICS)),the data points published in the thesis (its Tables 11.1-11.3) and not this run,$(notdir $(SCORED_METRICS)))
$(OUT)/report.md: $(OUT)/table91.tsv $(OUT)/metrics.tsv $(OUT)/correlations.tsv $(MOVES:%=%/epochs.png) \
	    $(MOVES:%=%/curve.png) $(FIG9) $(FIG10) $(FIGURES) $(VIDEOS) $(BODIES) $(OUT)/recovery.png \
	    $(OUT)/contact.tsv
	kreport -l 'kskel experiment' -k $(OUT)/correlations.tsv \
	    -M 'Table 9.1, computed by this run: validation loss, one-step predictions on the validation windows (val_mse, val_mae, ca, fse, lle, tbe) and the $(REPORT_WINDOW) s rollout; rows kcontact: the rollout'"'"'s foot slide with contacts from the foot-contact classifier (kcontact), not from the net, and ca_net, how often the net'"'"'s own contacts agree with the classifier'"'"'s' \
	    -K 'Table 11.4 from $(METRICS_SOURCE) against $(SCORES_SOURCE)' \
	    $(foreach m,$(MOVEMENTS),-F $(m)/epochs.png='$(m): loss per epoch' \
	        -F $(m)/curve.png='$(m): body matching, limb length and energy over the rollout') \
	    $(FIG9_CAPTIONS) \
	    -F fig10-1.png='Figure 10.1: question 1 (similarity), mean score per movement, from $(SCORES_SOURCE)' \
	    -F fig10-2.png='Figure 10.2: question 3 (foot sliding), mean score per movement, from $(SCORES_SOURCE)' \
	    -F fig10-3.png='Figure 10.3: question 5 (naturalness), mean score per movement, from $(SCORES_SOURCE)' \
	    -F fig11-1.png='Figure 11.1: body matching error against the similarity score, from $(METRICS_SOURCE)' \
	    -F fig11-2.png='Figure 11.2b: front-view foot slide (FSE_XY) against the foot slide score, from $(METRICS_SOURCE)' \
	    -F fig11-3.png='Figure 11.3: limb length error against the naturalness score, from $(METRICS_SOURCE)' \
	    -F recovery.png='Push recovery: seconds until body matching and energy are back in the band of before the push, per movement and push size (recovery.tsv; gaps: did not recover)' \
	    $(if $(RENDER),$(foreach m,$(MOVEMENTS),-F $(m)/rollout.mp4='$(m): rollout over its reference')) \
	    $(if $(BODY),$(foreach m,$(MOVEMENTS),-F $(m)/body.png='$(m): the rollout half way, as bodies over its reference')) \
	    $(if $(and $(BODY),$(RENDER)),$(foreach m,$(MOVEMENTS),-F $(m)/rollout-body.mp4='$(m): rollout as bodies over its reference')) \
	    $(OUT)/table91.tsv $(OUT)/contact.tsv -o $@

clean:
	rm -rf $(OUT)

.PHONY: all demo clean
include $(EXPERIMENTS)/study.mk
