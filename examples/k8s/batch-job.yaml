# A futurist batch as a Kubernetes Indexed Job: each of the `completions`
# pods runs one shard of the job file (`--shard auto/16` reads the pod's
# JOB_COMPLETION_INDEX; keep 16 equal to `completions`), `parallelism` at a
# time, over a shared ReadWriteMany volume holding the job file, its inputs
# and the outputs. No coordinator: a failed pod is retried and `--resume`
# skips what is done. Afterwards, collect the gallery with collect-job.yaml.
#
#   kubectl apply -f examples/k8s/batch-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/futurist-batch
#   kubectl apply -f examples/k8s/collect-job.yaml
#
# The image is the repository's Dockerfile (docker build -t futurist .),
# pushed where the cluster can pull it; copy jobs.toml and its inputs into
# the volume first (e.g. kubectl cp into a pod that mounts it).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: futurist-data
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: futurist-batch
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 4
  # Each index (shard) is retried twice; the others go on (Kubernetes >= 1.29).
  # A shard with a failed sculpture exits 1, so its retries redo only that
  # job (--resume) and the Job ends Failed: collect anyway to see which.
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: futurist
          image: futurist:latest
          workingDir: /data
          command: ["futurist", "batch", "jobs.toml", "--resume", "--shard", "auto/16"]
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: futurist-data
