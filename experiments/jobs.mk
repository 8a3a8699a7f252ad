# jobs.mk - run a list of independent jobs, one shell command per line of
# $(JOBS), as make targets, so `make -j N` runs N at a time and an
# interrupted run redoes only the jobs that had not finished.
#
#   make -f jobs.mk JOBS=stage1.jobs [-j N]
#
# Job I's command goes into $(JOBS).d/I.sh and a stamp $(JOBS).d/I.done
# marks it finished; ktrain writes each score file by rename, so a killed
# job leaves no score behind.
JOBS ?=
DIR := $(JOBS).d
N := $(shell test -f '$(JOBS)' && wc -l < '$(JOBS)')
IDS := $(shell seq 1 $(or $(N),0))

all: $(IDS:%=$(DIR)/%.done)

$(DIR)/%.sh: $(JOBS)
	@mkdir -p $(DIR)
	@sed -n '$*p' '$(JOBS)' > $@.tmp && mv $@.tmp $@

$(DIR)/%.done: $(DIR)/%.sh
	sh -e $<
	@touch $@

.PHONY: all
.SECONDARY:
