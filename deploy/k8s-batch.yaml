# A Monte Carlo batch as a Kubernetes Indexed Job: pod i runs shard i of `completions`, the same batch
# deploy/slurm-batch.sh runs by default (Task 2, 1000 episodes, seed 0, 16 shards; CI checks that they agree).
#   kubectl apply -f deploy/k8s-batch.yaml
#   kubectl wait --for=condition=complete job/ltl-twin-batch --timeout=2h
#   ltl-twin batch merge /runs/task2-shard-* --out /runs/task2     # on the shared volume, afterwards
# Each pod writes its shard to the shared volume. A pod that fails is run again for its index only, once
# (backoffLimitPerIndex, Kubernetes 1.33 and later); a shard whose episodes fail (ltl-twin's exit 1) is a
# success, its results written; bad input (exit 2) fails its index at once.
# The image is yours: any image with the ltl-twin binary and this repository's specs/, scenes/ and assets/.
apiVersion: batch/v1
kind: Job
metadata:
  name: ltl-twin-batch
spec:
  completionMode: Indexed
  completions: 16          # number of shards (M)
  parallelism: 16
  backoffLimitPerIndex: 1  # a failed shard's pod is run again once; the other shards are not
  podFailurePolicy:
    rules:
      - action: FailIndex  # bad input or an unwritable output: running it again would not help
        onExitCodes: { containerName: batch, operator: In, values: [2] }
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: batch
          image: ltl-twin:latest
          workingDir: /ltl-twin
          resources:
            requests: { cpu: "2", memory: 1Gi }
          command: ["/bin/sh", "-c"]
          # JOB_COMPLETION_INDEX is set by Kubernetes in every pod of an Indexed Job (K).
          args:
            - >-
              ltl-twin batch specs/task2.toml --episodes 1000 --seed 0
              --shard "$JOB_COMPLETION_INDEX/16" --threads 2
              --out "/runs/task2-shard-$JOB_COMPLETION_INDEX" || { rc=$?; [ "$rc" -eq 1 ] || exit "$rc"; }
          volumeMounts:
            - { name: runs, mountPath: /runs }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: ltl-twin-runs }
