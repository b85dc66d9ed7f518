# After futurist-batch completes: index.json, gallery.html and
# contact-sheet.png for the whole batch, written into the shared volume.
#
#   kubectl apply -f examples/k8s/collect-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: futurist-collect
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: futurist
          image: futurist:latest
          workingDir: /data
          command: ["futurist", "batch", "jobs.toml", "--collect"]
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: futurist-data
