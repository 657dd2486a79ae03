# A Monte Carlo batch as a Kubernetes Indexed Job: pod i runs shard i of `completions`.
# Each pod writes its shard to the shared volume; merge them afterwards:
#   ltl-twin batch merge /runs/task2-shard-* --out /runs/task2
# The image is yours: any image with the ltl-twin binary and this repository's specs/, scenes/ and assets/.
apiVersion: batch/v1
kind: Job
metadata:
  name: ltl-twin-batch
spec:
  completionMode: Indexed
  completions: 16          # number of shards (M)
  parallelism: 16
  backoffLimit: 0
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
              --out "/runs/task2-shard-$JOB_COMPLETION_INDEX" || [ $? -eq 1 ]
          volumeMounts:
            - { name: runs, mountPath: /runs }
      volumes:
        - name: runs
          persistentVolumeClaim: { claimName: ltl-twin-runs }
